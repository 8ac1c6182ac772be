//! The egui app: chat, graph editor, MDSL text editor, scene editor, 3D viewport and run timeline in one
//! eframe window. A layer on top of the core modules; nothing below it knows of egui.

mod app;
mod ask;
mod document;
#[cfg(not(target_arch = "wasm32"))]
pub mod eval_panel;
pub mod graph;
mod highlight;
mod inspector;
mod run_state;
pub mod scene_editor;
mod session;
mod viewport;

pub use app::{
    demo, BtApp, ChatEntry, ChatSession, ChatState, ModelSettings, ProviderKind, StartOptions,
};
pub use document::{changed_between, Document};
pub use run_state::{Frame, PerceptionKind, RunState};
pub use session::Session;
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
