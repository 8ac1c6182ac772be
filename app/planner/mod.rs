//! Planning with a VLM (Wake et al. 2025): pre-prompts, reply parsing, compiling into the goal-check
//! template, and the conversation that ties them together. No network and no UI here: the CLI and the app
//! make the model calls themselves.
//!
//! - [`prompts`]: the prompt files of `prompts/` (editable; built in for the web), scenario overrides,
//!   and the messages built from them ([`build_plan_messages`], [`self_prompt_request`]).
//! - [`parse_reply`]: the model's dictionary of MAIN_SEQUENCE, ULTIMATE_GOAL and WHERE_TO_CHECK_GOAL,
//!   read tolerantly (fences, Python quoting, missing commas, comments).
//! - [`compile`]: MAIN_SEQUENCE wrapped into `root { selector { GoalCheck retry [N] { sequence { sequence
//!   { MAIN_SEQUENCE } GoalCheck } } } }`.
//! - [`Conversation`]: first turn, refinements, verification, automatic feedback, versions.
//! - [`plan_turn`]: one planning turn run to its end with a caller-supplied model call (the CLI's
//!   `plan` and `eval`), [`node_definitions_file`] and [`check_sampling`] beside it.
//! - [`parse_visual_answer`]: the yes/no answer of a visual check.

mod compile;
mod conversation;
mod literal;
pub mod prompts;
mod reply;
mod turn;
mod visual;

pub use compile::{compile, CompileError, DEFAULT_RETRIES, GOAL_CHECK};
pub use conversation::{
    Conversation, ConversationData, Pending, Settings, TurnOutcome, Unverified, Version,
};
pub use prompts::{
    build_plan_messages, build_plan_messages_with, environment_text, node_definitions_file_text,
    node_definitions_text, self_prompt_request, EnvironmentView, PromptError, PromptFile,
    PromptPart, PromptSet, Turn, ACKNOWLEDGEMENT, DEFAULT_TEMPERATURE, DEFAULT_TOP_P,
    VISUAL_TEMPERATURE,
};
#[cfg(not(target_arch = "wasm32"))]
pub use prompts::{load_prompts, prompt_dir};
pub use reply::{parse_reply, PlanReply, ReplyError};
#[cfg(not(target_arch = "wasm32"))]
pub use turn::node_definitions_file;
pub use turn::{check_sampling, plan_turn, PlanResult, PlanStop};
pub use visual::{parse_visual_answer, VisualAnswer};

use crate::model::{Message, Part, Role};

/// Messages as people read them: `=== role ===` headers, then the text (images as a one-line note).
pub fn messages_text(messages: &[Message]) -> String {
    let mut out = String::new();
    for (i, m) in messages.iter().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        out.push_str("=== ");
        out.push_str(match m.role {
            Role::System => "system",
            Role::User => "user",
            Role::Assistant => "assistant",
        });
        out.push_str(" ===\n");
        for p in &m.parts {
            match p {
                Part::Text { text } => {
                    out.push_str(text);
                    out.push('\n');
                }
                Part::Image { url } => {
                    out.push_str(&format!("[image, {} characters of data URL]\n", url.len()));
                }
            }
        }
    }
    out
}
