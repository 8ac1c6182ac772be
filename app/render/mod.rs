//! The 3D view: a small wgpu renderer for scenes of primitives (boxes, cylinders, spheres, capsules, open
//! cups, liquid discs, checkered floors), independent of any UI.
//!
//! The core entry point is [`Renderer::render`] (or [`Renderer::render_to`] with a [`RenderTarget`]),
//! which records the passes drawing a [`RenderScene`] through a [`Camera`] into a colour view (normally
//! `Rgba8Unorm`) and a [`DEPTH_FORMAT`] depth view. The fragment shader writes sRGB-encoded colour, so the
//! bytes that [`Readback`] copies back are valid PNG pixels ([`encode_png`]). Natively,
//! [`OffscreenRenderer`] owns a device and renders straight to bytes; on the web everything but the
//! blocking parts compiles.
//!
//! In an `egui_wgpu` paint callback: keep a [`Renderer`], a [`RenderTarget::for_renderer`] and a
//! [`Blit`] for egui's target format in `callback_resources`; in `prepare`, call
//! [`RenderTarget::ensure_size`] with the rect's pixel size (rebuild the blit bind group when it returns
//! true) and [`Renderer::render_to`] with egui's encoder; in `paint`, call [`Blit::draw`].
//!
//! World coordinates are Z-up and in metres (ROS convention); colours are linear RGBA.

mod blit;
mod camera;
mod error;
mod frame;
mod ids;
pub mod mesh;
#[cfg(not(target_arch = "wasm32"))]
mod offscreen;
mod pipeline;
mod png;
mod readback;
mod renderer;
mod scene;
mod shadow;
mod target;

pub use blit::Blit;
pub use camera::Camera;
pub use error::RenderError;
pub use frame::MAX_OCCLUDERS;
pub use ids::{Group, IdImage, ObjectId, Part};
#[cfg(not(target_arch = "wasm32"))]
pub use offscreen::{render_to_rgba, OffscreenRenderer, OFFSCREEN_FORMAT, OFFSCREEN_SAMPLES};
pub use pipeline::{DEPTH_FORMAT, ID_FORMAT};
pub use png::encode_png;
#[cfg(not(target_arch = "wasm32"))]
pub use png::write_png;
pub use readback::{padded_bytes_per_row, Readback};
pub use renderer::Renderer;
pub use scene::{
    Lighting, Pattern, Primitive, RenderScene, Shape, CUP_BOTTOM_FRACTION, CUP_WALL_FRACTION,
};
pub use shadow::SHADOW_MAP_SIZE;
pub use target::RenderTarget;
