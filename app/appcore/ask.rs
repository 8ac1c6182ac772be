//! "Ask me" perception: each visual check pauses the run and the person is shown the question with the
//! head camera's view (the app's window draws it, see `ui::ask`); the answer goes into the run (and its
//! trace) like a model's, answered by "person".
//!
//! The run waits through the same mechanism as a VLM's answer ([`crate::sim::Deferred`]): nothing moves
//! until the person answers. Natively the head-camera image is rendered on a worker thread (as the VLM
//! path does) and kept as the answer's evidence; in the browser it is rendered through the page's GPU
//! device and read back without blocking (as the browser's VLM path does), and kept the same way.

use super::run_state::{PerceptionKind, RunState};
use super::Backends;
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
    /// Starts asking `question`: its image renders through `backends` (a worker thread natively, the page's
    /// GPU in the browser); `wake` repaints when done.
    pub fn new(
        question: PendingQuestion,
        backends: &Backends,
        wake: crate::model::Wake,
    ) -> PersonAsk {
        let job = (backends.picture)(&question, wake);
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

/// Natively: renders the question's head-camera image on a worker thread; `wake` repaints when done.
#[cfg(not(target_arch = "wasm32"))]
pub fn render_on_worker(
    q: &PendingQuestion,
    wake: crate::model::Wake,
) -> Option<Receiver<Result<Picture, String>>> {
    let (tx, rx) = std::sync::mpsc::channel();
    let (scene, camera) = (q.scene.clone(), q.camera);
    std::thread::spawn(move || {
        let _ = tx.send(render_blocking(&scene, &camera));
        wake();
    });
    Some(rx)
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
pub fn sync(run: &mut RunState, backends: &Backends, wake: crate::model::Wake) {
    if run.perception != PerceptionKind::Ask {
        run.person = None;
        return;
    }
    match run.run.waiting().cloned() {
        Some(p) => {
            if !run.person.as_ref().is_some_and(|a| a.is(&p)) {
                run.person = Some(PersonAsk::new(p, backends, wake));
            }
        }
        None => run.person = None,
    }
    if let Some(a) = &mut run.person {
        a.poll();
    }
}
