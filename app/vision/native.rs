//! The blocking evaluator for headless runs: one offscreen renderer and one model provider, answering the
//! run's waiting visual checks one after another on the calling (worker) thread.

use super::{evidence, failure_message, judgement_of, request_for, IMAGE_SIZE};
use crate::model::{spawn, Provider};
use crate::planner::PromptSet;
use crate::render::{encode_png, OffscreenRenderer};
use crate::sim::{Evidence, Judgement, PendingQuestion, SimRun};
use std::sync::Arc;

/// Answers a [`SimRun`]'s waiting visual checks with a VLM: renders the head camera, asks, feeds the
/// judgement back with the image, prompt and reply as evidence.
pub struct VlmEvaluator {
    renderer: OffscreenRenderer,
    provider: Arc<Provider>,
    prompts: PromptSet,
    calls: u64,
}

impl VlmEvaluator {
    /// An evaluator with its own renderer (slow to open: share the evaluator across trials of a thread).
    pub fn new(provider: Arc<Provider>, prompts: PromptSet) -> Result<VlmEvaluator, String> {
        let renderer = OffscreenRenderer::new()
            .map_err(|e| format!("visual checks need a renderer for the camera image: {e}"))?;
        Ok(VlmEvaluator {
            renderer,
            provider,
            prompts,
            calls: 0,
        })
    }

    /// How many model calls this evaluator made.
    pub fn calls(&self) -> u64 {
        self.calls
    }

    /// Answers the visual check `run` waits on, if any. `Ok(false)` when nothing was waiting; `Err` when
    /// the image could not be rendered or the model could not be asked (the run cannot go on honestly).
    pub fn answer(&mut self, run: &mut SimRun) -> Result<bool, String> {
        let Some(pending) = run.waiting().cloned() else {
            return Ok(false);
        };
        self.calls += 1;
        let (judgement, evidence) =
            ask_blocking(&mut self.renderer, &self.provider, &self.prompts, &pending)?;
        Ok(run.answer(judgement, Some(evidence)))
    }
}

/// One visual check, blocking the calling thread: renders `pending`'s head-camera view with `renderer`,
/// asks the model with the self-prompt, and returns the judgement with its evidence. `Err` when the image
/// cannot be rendered or the model cannot be asked. Shared by [`VlmEvaluator`] and the app's worker thread.
pub fn ask_blocking(
    renderer: &mut OffscreenRenderer,
    provider: &Arc<Provider>,
    prompts: &PromptSet,
    pending: &PendingQuestion,
) -> Result<(Judgement, Evidence), String> {
    let (w, h) = IMAGE_SIZE;
    let rgba = renderer
        .render(&pending.scene, &pending.camera, w, h)
        .map_err(|e| format!("rendering the head camera: {e}"))?;
    let png = encode_png(w, h, &rgba).map_err(|e| format!("encoding the camera image: {e}"))?;
    let req = request_for(prompts, pending, &png);
    let reply = spawn(provider.clone(), req.clone(), false)
        .wait()
        .map_err(|e| failure_message(&pending.question.text, &e))?;
    Ok((judgement_of(&reply.text), evidence(&req, png, &reply)))
}
