//! "Ask me" perception in the app: each visual check pauses the run and a window shows the question with
//! the head camera's view and Yes / No buttons; the answer goes into the run (and its trace) like a
//! model's, answered by "person".
//!
//! The run waits through the same mechanism as a VLM's answer ([`crate::sim::Deferred`]): nothing moves
//! until the person answers. Natively the head-camera image is rendered on a worker thread (as the VLM
//! path does) and kept as the answer's evidence; in the browser it is rendered through the page's GPU
//! device and read back without blocking (as the browser's VLM path does), and kept the same way.

use super::run_state::{PerceptionKind, RunState};
use crate::sim::{Evidence, Judgement, PendingQuestion, PERSON};
use std::sync::mpsc::Receiver;

/// The head-camera image of a question, as rendered: RGBA for the window, PNG for the trace.
#[derive(Clone)]
pub struct Picture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// sRGB RGBA8 bytes.
    pub rgba: Vec<u8>,
    /// The same image as PNG.
    pub png: Vec<u8>,
}

/// The question a person is being asked, with its image once rendered.
pub struct PersonAsk {
    /// The waiting question.
    pub question: PendingQuestion,
    job: Option<Receiver<Result<Picture, String>>>,
    /// The rendered image, or why there is none.
    pub picture: Option<Result<Picture, String>>,
}

impl PersonAsk {
    /// Starts asking `question`: natively its image renders on a worker thread; `wake` repaints when done.
    pub fn new(question: PendingQuestion, wake: impl Fn() + Send + 'static) -> PersonAsk {
        let job = start_render(&question, wake);
        PersonAsk {
            picture: if job.is_none() {
                Some(Err(
                    "no GPU device for the camera image: the view is drawn live; no image is kept"
                        .into(),
                ))
            } else {
                None
            },
            question,
            job,
        }
    }

    /// Takes the rendered image when the worker is done.
    pub fn poll(&mut self) {
        if let Some(rx) = &self.job {
            match rx.try_recv() {
                Ok(p) => {
                    self.picture = Some(p);
                    self.job = None;
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => {}
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    self.picture = Some(Err("the camera image's worker stopped".into()));
                    self.job = None;
                }
            }
        }
    }

    /// Whether this is the question `p`.
    pub fn is(&self, p: &PendingQuestion) -> bool {
        self.question.question == p.question && self.question.time == p.time
    }
}

/// Size of the image a person is shown (the VLM's size).
pub const IMAGE_SIZE: (u32, u32) = crate::vision::IMAGE_SIZE;

#[cfg(not(target_arch = "wasm32"))]
fn start_render(
    q: &PendingQuestion,
    wake: impl Fn() + Send + 'static,
) -> Option<Receiver<Result<Picture, String>>> {
    let (tx, rx) = std::sync::mpsc::channel();
    let (scene, camera) = (q.scene.clone(), q.camera);
    std::thread::spawn(move || {
        let _ = tx.send(render_blocking(&scene, &camera));
        wake();
    });
    Some(rx)
}

#[cfg(target_arch = "wasm32")]
fn start_render(
    q: &PendingQuestion,
    wake: impl Fn() + Send + 'static,
) -> Option<Receiver<Result<Picture, String>>> {
    super::app::web_browser::person_picture(q, wake)
}

/// Renders the head camera on the calling (worker) thread with one renderer per app, opened once.
#[cfg(not(target_arch = "wasm32"))]
fn render_blocking(
    scene: &crate::render::RenderScene,
    camera: &crate::render::Camera,
) -> Result<Picture, String> {
    use crate::render::{encode_png, OffscreenRenderer};
    use std::sync::{Mutex, OnceLock};
    static RENDERER: OnceLock<Mutex<Result<OffscreenRenderer, String>>> = OnceLock::new();
    let cell =
        RENDERER.get_or_init(|| Mutex::new(OffscreenRenderer::new().map_err(|e| e.to_string())));
    let mut guard = cell.lock().map_err(|_| "the renderer is unavailable")?;
    let renderer = guard
        .as_mut()
        .map_err(|e| format!("no renderer for the camera image: {e}"))?;
    let (width, height) = IMAGE_SIZE;
    let rgba = renderer
        .render(scene, camera, width, height)
        .map_err(|e| format!("rendering the head camera: {e}"))?;
    let png = encode_png(width, height, &rgba).map_err(|e| e.to_string())?;
    Ok(Picture {
        width,
        height,
        rgba,
        png,
    })
}

/// The person's answer to the waiting question, with what they were shown as evidence.
pub fn answer(run: &mut RunState, yes: bool) -> bool {
    let Some(ask) = run.person.take() else {
        return false;
    };
    let image_png = match &ask.picture {
        Some(Ok(p)) => p.png.clone(),
        _ => Vec::new(),
    };
    let word = if yes { "yes" } else { "no" };
    let reason = format!("a person answered {word}");
    let judgement = if yes {
        Judgement::Yes(reason)
    } else {
        Judgement::No(reason)
    };
    let evidence = Evidence {
        image_png,
        prompt: ask.question.question.text.clone(),
        reply: word.into(),
        model: PERSON.into(),
    };
    run.run.answer(judgement, Some(evidence))
}

/// Keeps `run.person` in step with the run: a new waiting question starts a new ask, an answered one
/// ends it. Call once a frame.
pub fn sync(run: &mut RunState, wake: impl Fn() + Send + 'static) {
    if run.perception != PerceptionKind::Ask {
        run.person = None;
        return;
    }
    match run.run.waiting().cloned() {
        Some(p) => {
            if !run.person.as_ref().is_some_and(|a| a.is(&p)) {
                run.person = Some(PersonAsk::new(p, wake));
            }
        }
        None => run.person = None,
    }
    if let Some(a) = &mut run.person {
        a.poll();
    }
}

/// The window with the question, the head camera's view and Yes / No; does nothing unless a person is
/// being asked. `has_gpu`: whether the viewport can draw the view live (the browser's way, and the
/// fallback when no image could be rendered).
pub fn window(ctx: &egui::Context, run: &mut RunState, has_gpu: bool) {
    let Some(ask) = &run.person else {
        return;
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
    if let Some(yes) = clicked {
        answer(run, yes);
    }
}
