//! What `bt-builder plan` and `bt-builder eval` share around a [`Conversation`]: one planning turn run to
//! its end (ask, call the model, receive, send the automatic feedback back), the node-definition file's
//! raw text for the paper's `NODE_DEFINITION_PLACEHOLDER`, and the check of the sampling options.

use super::conversation::{Conversation, TurnOutcome, Unverified};
use super::prompts::PromptError;
use crate::model::{ChatReply, ChatRequest};
use crate::tree::Tree;
use crate::verify::Finding;

/// How a planning turn ended when the model was asked (see [`plan_turn`]).
#[derive(Debug, Clone, PartialEq)]
pub enum PlanResult {
    /// A reply compiled into a tree without verifier errors.
    Accepted {
        /// The tree, with positions in `mdsl`.
        tree: Tree,
        /// The tree as canonical MDSL.
        mdsl: String,
        /// The verifier's warnings.
        warnings: Vec<Finding>,
    },
    /// No usable tree: the last reply was rejected and no feedback round was left (or allowed).
    Failed {
        /// Why the last reply was rejected.
        reason: String,
        /// The last reply's tree when it compiled and only the verifier objected.
        unverified: Option<Box<Unverified>>,
        /// The newest reply of the turn that compiled with verifier errors (any round), to keep by hand.
        newest_unverified: Option<Box<Unverified>>,
    },
}

/// Why a planning turn stopped without a judged reply.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanStop<E> {
    /// The request could not be built (an empty instruction, a broken prompt file).
    Ask(PromptError),
    /// The model call failed (the caller's error: unreachable, budget used up, ...).
    Call(E),
}

/// Runs one planning turn for `instruction` to its end: asks, hands each request to `call` (which sends
/// it and waits for the reply; the caller decides how: streamed, gated, budgeted), receives the reply,
/// and sends the conversation's automatic feedback back as long as it offers one. `on_rejected(reason,
/// feedback_follows)` hears of every rejected reply. Blocks as long as `call` does.
pub fn plan_turn<E>(
    conv: &mut Conversation,
    instruction: &str,
    mut call: impl FnMut(ChatRequest) -> Result<ChatReply, E>,
    mut on_rejected: impl FnMut(&str, bool),
) -> Result<PlanResult, PlanStop<E>> {
    let mut req = conv.ask(instruction, None).map_err(PlanStop::Ask)?;
    let mut newest_unverified: Option<Box<Unverified>> = None;
    loop {
        let reply = call(req).map_err(PlanStop::Call)?;
        match conv.receive(&reply.text) {
            TurnOutcome::Accepted {
                tree,
                mdsl,
                warnings,
                ..
            } => {
                return Ok(PlanResult::Accepted {
                    tree,
                    mdsl,
                    warnings,
                })
            }
            TurnOutcome::Rejected {
                reason,
                feedback,
                unverified,
            } => {
                on_rejected(&reason, feedback.is_some());
                if unverified.is_some() {
                    newest_unverified.clone_from(&unverified);
                }
                match feedback {
                    Some(f) => req = f,
                    None => {
                        return Ok(PlanResult::Failed {
                            reason,
                            unverified,
                            newest_unverified,
                        })
                    }
                }
            }
        }
    }
}

/// The raw text of the node-definition file the planner quotes for `NODE_DEFINITION_PLACEHOLDER`:
/// `actions` when given (an evaluation case's own file), else the scene folder's actions file; `None`
/// when it cannot be read (the prompt then shows the actions as rendered from the parsed set).
#[cfg(not(target_arch = "wasm32"))]
pub fn node_definitions_file(
    scene_dir: &std::path::Path,
    actions: Option<&std::path::Path>,
) -> Option<String> {
    let path = match actions {
        Some(p) => p.to_path_buf(),
        None => crate::scene::find_scene_files(scene_dir).ok()?.actions,
    };
    std::fs::read_to_string(path).ok()
}

/// Checks the sampling options of plan requests: a temperature from 0 up and a `top_p` above 0 and at
/// most 1; the error names the option (`--temperature`, `--top-p`).
pub fn check_sampling(temperature: f32, top_p: f32) -> Result<(), String> {
    if !temperature.is_finite() || temperature < 0.0 {
        return Err(format!(
            "--temperature must be a number from 0 up, not {temperature}"
        ));
    }
    if !(top_p > 0.0 && top_p <= 1.0) {
        return Err(format!(
            "--top-p must be above 0 and at most 1, not {top_p}"
        ));
    }
    Ok(())
}
