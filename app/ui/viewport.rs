//! The 3D viewport: the renderer's output shown inside egui through an `egui_wgpu` paint callback, with an
//! orbit camera (drag to orbit, right-drag or shift-drag to pan, scroll to zoom) and the robot's head
//! camera as an inset.
//!
//! egui's render pass has no depth buffer, so each view renders into its own colour + depth textures in
//! `prepare` and only a textured triangle is drawn in egui's pass (see `render::Blit`).

use crate::render::{Blit, Camera, RenderScene, RenderTarget, Renderer};
use egui_wgpu::wgpu;
use nalgebra::Point3;
use std::collections::HashMap;
use std::sync::Arc;

/// GPU objects shared by every view, kept in egui_wgpu's callback resources.
pub struct ViewportResources {
    renderer: Renderer,
    blit: Blit,
    targets: HashMap<u64, (RenderTarget, wgpu::BindGroup)>,
}

/// Installs the viewport's GPU objects into an egui_wgpu render state; call once at start.
pub fn install(rs: &egui_wgpu::RenderState) {
    let renderer = Renderer::with_sample_count(&rs.device, wgpu::TextureFormat::Rgba8Unorm, 1);
    let blit = Blit::new(&rs.device, rs.target_format, 1);
    rs.renderer
        .write()
        .callback_resources
        .insert(ViewportResources {
            renderer,
            blit,
            targets: HashMap::new(),
        });
}

struct ViewCallback {
    key: u64,
    scene: Arc<RenderScene>,
    camera: Camera,
    size: (u32, u32),
}

impl egui_wgpu::CallbackTrait for ViewCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        _queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = resources.get_mut::<ViewportResources>() else {
            return Vec::new();
        };
        let ViewportResources {
            renderer,
            blit,
            targets,
        } = res;
        let entry = targets.entry(self.key).or_insert_with(|| {
            let t = RenderTarget::for_renderer(device, renderer, self.size);
            let bg = blit.bind_group(device, &t.color_view);
            (t, bg)
        });
        if entry.0.ensure_size(device, self.size) {
            entry.1 = blit.bind_group(device, &entry.0.color_view);
        }
        renderer.render_to(encoder, &entry.0, &self.scene, &self.camera);
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(res) = resources.get::<ViewportResources>() {
            if let Some((_, bg)) = res.targets.get(&self.key) {
                res.blit.draw(pass, bg);
            }
        }
    }
}

/// An orbit camera around a target point, Z up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// The point looked at.
    pub target: [f32; 3],
    /// Heading around Z, radians.
    pub yaw: f32,
    /// Elevation above the floor plane, radians.
    pub pitch: f32,
    /// Distance from the target, metres.
    pub distance: f32,
}

impl Default for Orbit {
    fn default() -> Self {
        Orbit {
            target: [0.5, 0.3, 0.5],
            yaw: -2.4,
            pitch: 0.62,
            distance: 4.2,
        }
    }
}

impl Orbit {
    /// The camera this orbit gives.
    pub fn camera(&self) -> Camera {
        let (cy, sy) = (self.yaw.cos(), self.yaw.sin());
        let (cp, sp) = (self.pitch.cos(), self.pitch.sin());
        let t = self.target;
        let eye = Point3::new(
            t[0] + self.distance * cp * cy,
            t[1] + self.distance * cp * sy,
            t[2] + self.distance * sp,
        );
        Camera::look_at(eye, Point3::new(t[0], t[1], t[2])).with_fovy_degrees(45.0)
    }

    /// Applies a drag (orbit, or pan with `pan`) and a scroll (zoom) in points.
    pub fn interact(&mut self, drag: egui::Vec2, pan: bool, scroll: f32) {
        if pan {
            let (cy, sy) = (self.yaw.cos(), self.yaw.sin());
            let k = self.distance * 0.0015;
            // Screen right is perpendicular to the view direction in the floor plane.
            self.target[0] += (sy * drag.x + cy * drag.y) * k;
            self.target[1] += (-cy * drag.x + sy * drag.y) * k;
        } else {
            self.yaw -= drag.x * 0.008;
            self.pitch = (self.pitch + drag.y * 0.006).clamp(0.05, 1.5);
        }
        if scroll != 0.0 {
            self.distance = (self.distance * (1.0 - scroll * 0.0015)).clamp(0.5, 30.0);
        }
    }
}

/// Paints `scene` seen by `camera` into `rect` (a view identified by `key`). Without a wgpu render state
/// it says so in the rectangle instead.
pub fn paint(
    ui: &mut egui::Ui,
    rect: egui::Rect,
    key: u64,
    scene: Arc<RenderScene>,
    camera: Camera,
    has_gpu: bool,
) {
    if !has_gpu {
        ui.painter()
            .rect_filled(rect, 4.0, egui::Color32::from_gray(40));
        ui.painter().text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            "3D view unavailable: no wgpu device",
            egui::FontId::proportional(14.0),
            egui::Color32::LIGHT_GRAY,
        );
        return;
    }
    let ppp = ui.ctx().pixels_per_point();
    let size = (
        (rect.width() * ppp).round().max(1.0) as u32,
        (rect.height() * ppp).round().max(1.0) as u32,
    );
    ui.painter().add(egui_wgpu::Callback::new_paint_callback(
        rect,
        ViewCallback {
            key,
            scene,
            camera,
            size,
        },
    ));
}
