//! The egui app: chat, graph editor, MDSL text editor, scene editor, 3D viewport and run timeline in one
//! eframe window. A layer on top of the core modules and the egui-free app core ([`crate::appcore`]):
//! panels read the core and send its commands; nothing below this module knows of egui.

mod app;
mod ask;
mod chat;
#[cfg(not(target_arch = "wasm32"))]
pub mod eval_panel;
pub mod graph;
mod highlight;
mod inspector;
mod log_window;
mod panels;
pub mod scene_editor;
pub mod scene_palette;
pub mod scene_view;
mod viewport;
#[cfg(target_arch = "wasm32")]
pub(crate) mod web_browser;

pub use crate::appcore::{
    changed_between, ChatEntry, ChatSession, ChatState, Document, Frame, ModelSettings,
    PerceptionKind, ProviderKind, RunState, Session, StartOptions,
};
pub use app::BtApp;
pub use chat::decode_png;
pub use viewport::Orbit;

/// Opens the app in a native window (blocks until it is closed).
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native(start: StartOptions) -> Result<(), String> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("BT Builder")
            .with_inner_size([1600.0, 960.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        persist_window: start.screenshot.is_none(),
        ..Default::default()
    };
    eframe::run_native(
        "bt-builder",
        options,
        Box::new(move |cc| Ok(Box::new(BtApp::new(cc, start)))),
    )
    .map_err(|e| e.to_string())
}
