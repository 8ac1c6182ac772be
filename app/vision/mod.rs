//! Visual checks answered by a vision-language model (the paper's self-prompting): when a `VisualCheck`
//! or `GoalCheck` waits ([`crate::sim::Deferred`]), its view is rendered from the robot's head camera, the
//! node's text goes into the self-prompt with the image, and the model's yes/no answer and reason decide the
//! node.
//!
//! The pieces here are shared by the headless CLI ([`VlmEvaluator`], blocking a worker thread) and the app
//! (which renders and calls asynchronously and feeds the same [`judgement_of`] result back).

use crate::model::{ChatReply, ChatRequest, ModelError, Part};
use crate::planner::{parse_visual_answer, self_prompt_request, PromptSet};
use crate::sim::{Evidence, Judgement, PendingQuestion};

/// Size of the head-camera image sent to the model, pixels (4:3, what GPT-4o reads at low cost).
pub const IMAGE_SIZE: (u32, u32) = (512, 384);

/// The request for one waiting visual check with its rendered image (PNG).
pub fn request_for(prompts: &PromptSet, pending: &PendingQuestion, png: &[u8]) -> ChatRequest {
    self_prompt_request(prompts, &pending.question.text, png)
}

/// The text of a request as a person reads it: every text part, images left out.
pub fn prompt_text(req: &ChatRequest) -> String {
    req.messages
        .iter()
        .flat_map(|m| m.parts.iter())
        .filter_map(|p| match p {
            Part::Text { text } => Some(text.as_str()),
            Part::Image { .. } => None,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Turns the model's reply into the node's judgement: yes or no with the model's reason, or "cannot judge"
/// with why the reply could not be read (the node then fails with that reason).
pub fn judgement_of(reply: &str) -> Judgement {
    match parse_visual_answer(reply) {
        Ok(a) if a.yes => Judgement::Yes(a.reason),
        Ok(a) => Judgement::No(a.reason),
        Err(why) => Judgement::CannotJudge(format!("the model's answer could not be read: {why}")),
    }
}

/// The evidence kept with an answer: the image, the question as sent, the reply.
pub fn evidence(req: &ChatRequest, png: Vec<u8>, reply: &ChatReply) -> Evidence {
    Evidence {
        image_png: png,
        prompt: prompt_text(req),
        reply: reply.text.clone(),
        model: reply.model.clone(),
    }
}

/// Why a run stops when the model cannot be asked at all (as opposed to answering unreadably).
pub fn failure_message(question: &str, e: &ModelError) -> String {
    format!("the visual check \"{question}\" could not be evaluated: {e}")
}

#[cfg(not(target_arch = "wasm32"))]
mod native;
#[cfg(not(target_arch = "wasm32"))]
pub use native::{ask_blocking, VlmEvaluator};
