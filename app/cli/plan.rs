//! `bt-builder plan`: one planning turn without the app. The instruction goes to the model with the
//! scene's pre-prompt; the reply is parsed, compiled into the goal-check template and verified; with
//! `--feedback N` an unusable reply goes back to the model with the reasons, at most N times. With
//! `--keep-unverified` a reply that compiled but has verifier errors is written all the same, marked
//! unverified, so the person can fix it by hand (exit status 1).

use super::provider::{choose, Chosen};
use super::{EXIT_FINDINGS, EXIT_OK, EXIT_UNREADABLE};
use crate::model::{spawn, CallEvent};
use crate::planner::{
    check_sampling, load_prompts, node_definitions_file, plan_turn, Conversation, PlanResult,
    PlanStop, Settings, Unverified,
};
use crate::scene::Scene;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// The options of `bt-builder plan`.
pub struct PlanArgs {
    /// The scene folder.
    pub scene: PathBuf,
    /// The user's instruction.
    pub instruction: String,
    /// `openai` or `replay:FILE`.
    pub provider: Option<String>,
    /// Where to write the tree (MDSL); standard output when absent.
    pub output: Option<PathBuf>,
    /// The prompts folder.
    pub prompts: Option<PathBuf>,
    /// The template's retry count.
    pub retries: u32,
    /// Automatic feedback rounds after an unusable reply (0: none).
    pub feedback: u32,
    /// Sampling temperature of the plan requests.
    pub temperature: f32,
    /// Nucleus sampling (`top_p`) of the plan requests.
    pub top_p: f32,
    /// Write a tree the verifier objected to, marked unverified (exit 1).
    pub keep_unverified: bool,
    /// Save the exchanges here.
    pub record: Option<PathBuf>,
    /// Stream the reply's text to standard error as it arrives.
    pub stream: bool,
}

/// The unverified tree's text: a comment saying so and listing the findings, then the tree.
fn unverified_text(u: &Unverified) -> String {
    let mut out = String::from("/*\n * UNVERIFIED: the model's tree");
    if !u.instruction.is_empty() {
        out.push_str(&format!(" for \"{}\"", u.instruction.replace('\n', " ")));
    }
    out.push_str(", written although the verifier found errors;\n * fix them by hand:\n");
    for f in &u.findings {
        let line = f.to_string().replace("*/", "* /").replace('\n', " ");
        out.push_str(&format!(" * - {line}\n"));
    }
    out.push_str(" */\n");
    out.push_str(&u.mdsl);
    out
}

/// Writes `text` to `path` atomically, or to standard output without a path; false when it failed.
fn write_out(path: Option<&std::path::Path>, text: &str, what: &str) -> bool {
    match path {
        Some(path) => {
            if let Err(e) = crate::scene::write_atomic(path, text.as_bytes()) {
                eprintln!("{}: cannot write: {e}", path.display());
                return false;
            }
            eprintln!("wrote the {what} to {}", path.display());
        }
        None => print!("{text}"),
    }
    true
}

fn finish(chosen: &Chosen, code: i32) -> i32 {
    match chosen.save_recording() {
        Ok(Some(m)) => eprintln!("{m}"),
        Ok(None) => {}
        Err(e) => {
            eprintln!("{e}");
            return code.max(EXIT_UNREADABLE);
        }
    }
    code
}

/// Plans; exit 0 with a verified tree written, 1 when no usable tree came out, 2 when an input cannot be
/// read or the model cannot be reached.
pub fn run(a: &PlanArgs) -> i32 {
    let scene = match Scene::load_dir(&a.scene) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("bt-builder plan: {e}");
            return EXIT_UNREADABLE;
        }
    };
    let prompts = match load_prompts(a.prompts.as_deref(), Some(&a.scene)) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("bt-builder plan: {e}");
            return EXIT_UNREADABLE;
        }
    };
    let chosen = match choose(a.provider.as_deref(), a.record.as_deref()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("bt-builder plan: {e}");
            return EXIT_UNREADABLE;
        }
    };
    if let Err(e) = check_sampling(a.temperature, a.top_p) {
        eprintln!("bt-builder plan: {e}");
        return EXIT_UNREADABLE;
    }
    let settings = Settings {
        retries: a.retries,
        feedback_rounds: a.feedback,
        auto_feedback: a.feedback > 0,
        temperature: a.temperature,
        top_p: a.top_p,
    };
    // The node-definition file's own text, for the paper's NODE_DEFINITION_PLACEHOLDER.
    let actions_file = node_definitions_file(&a.scene, None);
    let mut conv = Conversation::new(prompts, scene.environment, scene.actions, settings)
        .with_actions_file(actions_file);
    let show = a.stream && std::io::stderr().is_terminal();
    let call = |req| {
        eprintln!("asking {} ...", chosen.provider.describe());
        let reply = spawn(chosen.provider.clone(), req, a.stream).wait_with(|e| match e {
            CallEvent::Delta(d) if show => {
                eprint!("{d}");
                let _ = std::io::stderr().flush();
            }
            CallEvent::Delta(_) => {}
            other => eprintln!("{other}"),
        });
        if show {
            eprintln!();
        }
        reply
    };
    let on_rejected = |reason: &str, more: bool| {
        eprintln!("the model's reply gave no usable tree:\n{reason}");
        if more {
            eprintln!("sending the reasons back to the model");
        }
    };
    match plan_turn(&mut conv, &a.instruction, call, on_rejected) {
        Err(PlanStop::Ask(e)) => {
            eprintln!("bt-builder plan: {e}");
            EXIT_UNREADABLE
        }
        Err(PlanStop::Call(e)) => {
            eprintln!("bt-builder plan: {e}");
            finish(&chosen, EXIT_UNREADABLE)
        }
        Ok(PlanResult::Accepted { mdsl, warnings, .. }) => {
            for w in &warnings {
                eprintln!("warning: {w}");
            }
            if !write_out(a.output.as_deref(), &mdsl, "verified tree") {
                return finish(&chosen, EXIT_UNREADABLE);
            }
            finish(&chosen, EXIT_OK)
        }
        Ok(PlanResult::Failed {
            newest_unverified: kept,
            ..
        }) => {
            if a.feedback == 0 {
                eprintln!("(--feedback N sends the reasons back to the model up to N times)");
            }
            match (&kept, a.keep_unverified) {
                (Some(u), true) => {
                    for f in &u.findings {
                        eprintln!("{f}");
                    }
                    if !write_out(
                        a.output.as_deref(),
                        &unverified_text(u),
                        "UNVERIFIED tree (fix the errors above by hand)",
                    ) {
                        return finish(&chosen, EXIT_UNREADABLE);
                    }
                }
                (Some(_), false) => eprintln!(
                    "(the reply compiled: --keep-unverified writes its tree all the same, to fix by hand)"
                ),
                (None, _) => {}
            }
            finish(&chosen, EXIT_FINDINGS)
        }
    }
}
