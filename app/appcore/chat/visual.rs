//! Visual checks a VLM answers during a run: when the run waits on a `VisualCheck` / `GoalCheck`, the head
//! camera is rendered and sent with the node's text to the model off the UI thread (through the core's
//! [`crate::appcore::Backends`]); the answer, its reason and the image go into the run and the chat.

use super::Entry;
use crate::appcore::AppCore;
#[cfg(not(target_arch = "wasm32"))]
use crate::model::Provider;
#[cfg(not(target_arch = "wasm32"))]
use crate::planner::PromptSet;
use crate::sim::{Evidence, Judgement};
#[cfg(not(target_arch = "wasm32"))]
use std::sync::Arc;

/// A visual check being answered off the UI thread.
pub struct VisualJob {
    /// The node's text.
    pub question: String,
    /// Where the answer arrives.
    pub rx: std::sync::mpsc::Receiver<Result<(Judgement, Evidence), String>>,
}

impl AppCore {
    pub(in crate::appcore) fn poll_visual(&mut self) {
        if let Some(job) = &self.chat.visual {
            match job.rx.try_recv() {
                Ok(result) => {
                    let question = job.question.clone();
                    self.chat.visual = None;
                    self.visual_done(question, result);
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => {}
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    self.chat.visual = None;
                    self.chat.visual_error = Some("the visual check's worker stopped".into());
                }
            }
            return;
        }
        if self.chat.visual_error.is_some() {
            return;
        }
        let vlm = crate::appcore::PerceptionKind::Vlm;
        if let Some(r) = self.run.as_mut().filter(|r| r.perception == vlm) {
            r.limits.max_model_calls = self.chat.settings.max_model_calls;
            if let Some(l) = r.limit_reached() {
                if r.run.waiting().is_some() {
                    self.chat.visual_error = Some(format!("The run {l}."));
                    r.playing = false;
                    r.paused_because = Some(l.to_string());
                }
                return;
            }
        }
        // Only a VLM run asks the model; "ask me" waits for the person (see `appcore::ask`).
        let Some(pending) = self
            .run
            .as_ref()
            .filter(|r| r.perception == vlm)
            .and_then(|r| r.run.waiting().cloned())
        else {
            return;
        };
        let provider = match self.chat.provider() {
            Ok(p) => p,
            Err(e) => {
                self.chat.visual_error = Some(e);
                return;
            }
        };
        let prompts = match super::plan::prompts_for(self) {
            Ok(p) => p,
            Err(e) => {
                self.chat.visual_error = Some(e);
                return;
            }
        };
        self.chat.status = format!("asking the model: \"{}\" …", pending.question.text);
        self.chat.visual = Some((self.backends.visual)(
            pending,
            provider,
            prompts,
            self.wake(),
        ));
    }

    fn visual_done(&mut self, question: String, result: Result<(Judgement, Evidence), String>) {
        self.chat.status.clear();
        match result {
            Ok((judgement, evidence)) => {
                let (answer, reason) = match &judgement {
                    Judgement::Yes(r) => ("yes", r.clone()),
                    Judgement::No(r) => ("no", r.clone()),
                    Judgement::CannotJudge(r) => ("cannot judge", r.clone()),
                    Judgement::Pending => ("pending", String::new()),
                };
                self.chat.images.push(evidence.image_png.clone());
                self.chat.entries.push(Entry::Visual {
                    question,
                    answer: answer.into(),
                    reason,
                    image: Some(self.chat.images.len() - 1),
                });
                if let Some(r) = &mut self.run {
                    r.run.answer(judgement, Some(evidence));
                }
            }
            Err(e) => {
                self.chat.entries.push(Entry::Error(e.clone()));
                self.chat.visual_error = Some(e);
                if let Some(r) = &mut self.run {
                    r.playing = false;
                    r.paused_because = Some("a visual check could not be evaluated".into());
                }
            }
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
/// Natively: renders the head camera and asks the model on a worker thread; `wake` repaints when done.
pub fn start_on_worker(
    pending: crate::sim::PendingQuestion,
    provider: Arc<Provider>,
    prompts: PromptSet,
    wake: crate::model::Wake,
) -> VisualJob {
    let (tx, rx) = std::sync::mpsc::channel();
    let question = pending.question.text.clone();
    std::thread::spawn(move || {
        let result = visual_blocking(&pending, provider, &prompts);
        let _ = tx.send(result);
        wake();
    });
    VisualJob { question, rx }
}

/// Renders the head camera and asks the model, on a worker thread (one renderer per app, opened once).
#[cfg(not(target_arch = "wasm32"))]
fn visual_blocking(
    pending: &crate::sim::PendingQuestion,
    provider: Arc<Provider>,
    prompts: &PromptSet,
) -> Result<(Judgement, Evidence), String> {
    use crate::render::OffscreenRenderer;
    use std::sync::{Mutex, OnceLock};
    static RENDERER: OnceLock<Mutex<Result<OffscreenRenderer, String>>> = OnceLock::new();
    let cell =
        RENDERER.get_or_init(|| Mutex::new(OffscreenRenderer::new().map_err(|e| e.to_string())));
    let mut guard = cell.lock().map_err(|_| "the renderer is unavailable")?;
    let renderer = guard
        .as_mut()
        .map_err(|e| format!("visual checks need a renderer for the camera image: {e}"))?;
    crate::vision::ask_blocking(renderer, &provider, prompts, pending)
}
