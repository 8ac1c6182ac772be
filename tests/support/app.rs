//! The real app in an egui_kittest harness, set up and driven the way the UI tests need it.

use bt_builder::appcore::Command;
use bt_builder::ui::{BtApp, ModelSettings, ProviderKind, StartOptions};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

/// The app as `start` opens it, in a 1600x960 window.
pub fn app_with(start: StartOptions) -> Harness<'static, BtApp> {
    Harness::builder()
        .with_size([1600.0, 960.0])
        .build_eframe(move |cc| BtApp::new(cc, start))
}

/// The app on the cafe demo without a session file, its chat pointed at the OpenAI-compatible server at
/// `base_url` (model `test-model`).
pub fn app_on_server(start: StartOptions, base_url: &str) -> Harness<'static, BtApp> {
    let mut h = app_with(start);
    settings(&mut h, |s| {
        s.provider = ProviderKind::OpenAi;
        s.base_url = base_url.to_string();
        s.model = "test-model".into();
    });
    h.run_steps(2);
    h
}

/// Changes the model settings as the settings window does: one [`Command::SetModelSettings`].
pub fn settings(h: &mut Harness<'static, BtApp>, f: impl FnOnce(&mut ModelSettings)) {
    let mut s = h.state().core().chat().settings.clone();
    f(&mut s);
    h.state_mut()
        .send(Command::SetModelSettings(Box::new(s)))
        .expect("settings apply");
}

/// Options without a session file (what most tests want).
pub fn no_session() -> StartOptions {
    StartOptions {
        no_session: true,
        ..Default::default()
    }
}

/// Picks "VLM" in the toolbar's perception menu, as a user does.
pub fn choose_vlm_perception(h: &mut Harness<'static, BtApp>) {
    h.get_by_value("ground truth").click();
    h.run_steps(2);
    h.get_by_label("VLM (model in chat settings)").click();
    h.run_steps(2);
}

/// Types `text` into the chat and clicks Send.
pub fn send_chat(h: &mut Harness<'static, BtApp>, text: &str) {
    *h.state_mut().chat_input_mut() = text.into();
    h.run_steps(1);
    h.get_by_label("Send").click();
    h.run_steps(1);
}
