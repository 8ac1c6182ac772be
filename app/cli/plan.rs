//! `bt-builder plan`: one planning turn without the app. The instruction goes to the model with the
//! scene's pre-prompt; the reply is parsed, compiled into the goal-check template and verified; with
//! `--feedback N` an unusable reply goes back to the model with the reasons, at most N times.

use super::provider::{choose, Chosen};
use super::{EXIT_FINDINGS, EXIT_OK, EXIT_UNREADABLE};
use crate::model::{spawn, CallEvent};
use crate::planner::{load_prompts, Conversation, Settings, TurnOutcome};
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
    /// Save the exchanges here.
    pub record: Option<PathBuf>,
    /// Stream the reply's text to standard error as it arrives.
    pub stream: bool,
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
    let settings = Settings {
        retries: a.retries,
        feedback_rounds: a.feedback,
        auto_feedback: a.feedback > 0,
    };
    let mut conv = Conversation::new(prompts, scene.environment, scene.actions, settings);
    let mut req = match conv.ask(&a.instruction, None) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("bt-builder plan: {e}");
            return EXIT_UNREADABLE;
        }
    };
    let show = a.stream && std::io::stderr().is_terminal();
    loop {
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
        let reply = match reply {
            Ok(r) => r,
            Err(e) => {
                eprintln!("bt-builder plan: {e}");
                return finish(&chosen, EXIT_UNREADABLE);
            }
        };
        match conv.receive(&reply.text) {
            TurnOutcome::Accepted { mdsl, warnings, .. } => {
                for w in &warnings {
                    eprintln!("warning: {w}");
                }
                match &a.output {
                    Some(path) => {
                        if let Err(e) = crate::scene::write_atomic(path, mdsl.as_bytes()) {
                            eprintln!("{}: cannot write: {e}", path.display());
                            return finish(&chosen, EXIT_UNREADABLE);
                        }
                        eprintln!("wrote the verified tree to {}", path.display());
                    }
                    None => print!("{mdsl}"),
                }
                return finish(&chosen, EXIT_OK);
            }
            TurnOutcome::Rejected { reason, feedback } => {
                eprintln!("the model's reply gave no usable tree:\n{reason}");
                match feedback {
                    Some(f) => {
                        eprintln!("sending the reasons back to the model");
                        req = f;
                    }
                    None => {
                        if a.feedback == 0 {
                            eprintln!(
                                "(--feedback N sends the reasons back to the model up to N times)"
                            );
                        }
                        return finish(&chosen, EXIT_FINDINGS);
                    }
                }
            }
        }
    }
}
