//! The "ask me" window: the question a person is being asked (see [`crate::appcore::PersonAsk`]), the head
//! camera's view and Yes / No; the answer is sent as [`Command::AnswerPerson`].

use crate::appcore::{Command, RunState, IMAGE_SIZE};

/// The window with the question, the head camera's view and Yes / No; does nothing unless a person is
/// being asked; returns the person's answer as a command. `has_gpu`: whether the viewport can draw the view live (the browser's way, and the
/// fallback when no image could be rendered).
pub fn window(ctx: &egui::Context, run: &RunState, has_gpu: bool) -> Option<Command> {
    let Some(ask) = &run.person else {
        return None;
    };
    let text = ask.question.question.text.clone();
    let time = ask.question.time;
    let mut clicked = None;
    egui::Window::new("Visual check: you answer")
        .id(egui::Id::new("ask_person"))
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::vec2(0.0, 0.0))
        .show(ctx, |ui| {
            ui.label(format!("At {time:.1} s the robot checks:"));
            ui.heading(format!("\u{201c}{text}\u{201d}"));
            ui.label("Is this true in what the head camera sees?");
            let (w, h) = IMAGE_SIZE;
            let size = egui::vec2(w as f32, h as f32) * 0.8;
            match &ask.picture {
                Some(Ok(p)) => {
                    let key = format!("ask_person_image_{time}_{text}");
                    let tex = ui.ctx().data_mut(|d| {
                        d.get_temp::<(String, egui::TextureHandle)>(egui::Id::new("ask_person_tex"))
                    });
                    let tex = match tex {
                        Some((k, t)) if k == key => t,
                        _ => {
                            let img = egui::ColorImage::from_rgba_unmultiplied(
                                [p.width as usize, p.height as usize],
                                &p.rgba,
                            );
                            let t = ui.ctx().load_texture(&key, img, Default::default());
                            ui.ctx().data_mut(|d| {
                                d.insert_temp(egui::Id::new("ask_person_tex"), (key, t.clone()))
                            });
                            t
                        }
                    };
                    ui.image((tex.id(), size));
                }
                None => {
                    ui.add_sized(size, egui::Spinner::new());
                }
                Some(Err(why)) => {
                    let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
                    super::viewport::paint(
                        ui,
                        rect,
                        0xa5c_0001,
                        std::sync::Arc::new(ask.question.scene.clone()),
                        ask.question.camera,
                        has_gpu,
                    );
                    ui.label(egui::RichText::new(why).small().weak());
                }
            }
            ui.horizontal(|ui| {
                if ui.button("Yes").clicked() {
                    clicked = Some(true);
                }
                if ui.button("No").clicked() {
                    clicked = Some(false);
                }
            });
        });
    clicked.map(Command::AnswerPerson)
}
