//! `bt-builder prompt`: print exactly the messages the planner would send for an instruction in a scene.

use super::{EXIT_OK, EXIT_UNREADABLE};
use crate::model::message_json;
use crate::planner::{build_plan_messages_with, load_prompts, messages_text};
use crate::scene::Scene;
use serde_json::Value;
use std::path::Path;

/// Builds the first plan request for `instruction` in the scene at `scene_dir` and prints its messages:
/// as text (`=== role ===` headers) or, with `as_json`, as the OpenAI `messages` array. Prompts come from
/// `prompts_dir`, else `BT_BUILDER_PROMPTS`, else `./prompts`, else the built-in set, with the scene's
/// `prompts/` overrides on top; standard error lists where each part came from.
pub fn run(
    scene_dir: &Path,
    instruction: &str,
    prompts_dir: Option<&Path>,
    retries: u32,
    as_json: bool,
) -> i32 {
    let scene = match Scene::load_dir(scene_dir) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("bt-builder prompt: {e}");
            return EXIT_UNREADABLE;
        }
    };
    let prompts = match load_prompts(prompts_dir, Some(scene_dir)) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("bt-builder prompt: {e}");
            return EXIT_UNREADABLE;
        }
    };
    for (part, origin) in prompts.origins() {
        eprintln!("{:<16} {origin}", format!("{part}:"));
    }
    // The node-definition file's own text, for the paper's NODE_DEFINITION_PLACEHOLDER.
    let actions_file = crate::scene::find_scene_files(scene_dir)
        .ok()
        .and_then(|f| std::fs::read_to_string(f.actions).ok());
    let messages = match build_plan_messages_with(
        &prompts,
        &scene.environment,
        &scene.actions,
        actions_file.as_deref(),
        instruction,
        retries,
    ) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("bt-builder prompt: {e}");
            return EXIT_UNREADABLE;
        }
    };
    if as_json {
        let array = Value::Array(messages.iter().map(message_json).collect());
        println!(
            "{}",
            serde_json::to_string_pretty(&array).unwrap_or_default()
        );
    } else {
        print!("{}", messages_text(&messages));
    }
    EXIT_OK
}
