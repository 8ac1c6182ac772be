//! `bt-builder run`: trials of a tree in the simulated scene, judged on the scene's criteria, in parallel.

use super::{load, EXIT_FINDINGS, EXIT_OK, EXIT_UNREADABLE};
use crate::scene::{Scene, Severity};
use crate::sim::{
    run_trial_with, table, totals, Deferred, Experiment, GroundTruth, Misjudging, Perception,
    Scripted, Setup, SimRun, TrialResult,
};
use crate::verify::verify;
use crate::vision::VlmEvaluator;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// The options of `bt-builder run`.
pub struct RunArgs {
    /// The scene folder.
    pub scene: PathBuf,
    /// The tree file.
    pub tree: PathBuf,
    /// How many trials.
    pub trials: usize,
    /// Seed of the first trial; trial k uses seed + k - 1.
    pub seed: u64,
    /// `truth`, `scripted:FILE` or `vlm`.
    pub perception: String,
    /// With `vlm`: `openai` or `replay:FILE` (default: openai when the environment names a server).
    pub provider: Option<String>,
    /// With `vlm`: the prompts folder (see [`crate::planner::prompt_dir`]).
    pub prompts: Option<PathBuf>,
    /// With `vlm`: save the model exchanges here.
    pub record: Option<PathBuf>,
    /// Misjudgement rate of stained empty cups (with `truth`).
    pub misjudge: f64,
    /// Where to write the traces (JSON lines).
    pub trace: Option<PathBuf>,
    /// Print JSON instead of a table.
    pub json: bool,
    /// Tick limit per trial.
    pub max_ticks: u64,
    /// Simulated-time limit per trial, seconds.
    pub max_sim_time: f64,
    /// Model-call limit per trial (visual checks answered by the VLM).
    pub max_model_calls: u64,
    /// A robot folder to use instead of the built-in cafe_bot.
    pub robot: Option<PathBuf>,
    /// Worker threads (0 = all cores).
    pub jobs: usize,
}

enum PerceptionChoice {
    Truth,
    Scripted(String),
    Vlm(super::provider::Chosen, crate::planner::PromptSet),
}

/// Loads a scene with its robot: the built-in cafe_bot, or the robot folder given.
pub fn load_setup(scene: &Scene, robot: Option<&Path>) -> Result<Setup, String> {
    match robot {
        Some(dir) => Setup::with_robot_dir(scene.environment.clone(), scene.actions.clone(), dir),
        None => Setup::with_cafe_bot(scene.environment.clone(), scene.actions.clone()),
    }
}

/// Runs the trials; see [`super::Command::Run`] for the exit codes.
pub fn run(a: &RunArgs) -> i32 {
    let scene = match Scene::load_dir(&a.scene) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let loaded = match load::tree_file(&a.tree) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let experiment = match std::fs::read_to_string(a.scene.join("experiment.json")) {
        Ok(t) => match Experiment::from_json_str(&t) {
            Ok(e) => e,
            Err(e) => {
                eprintln!("{}: {e}", a.scene.join("experiment.json").display());
                return EXIT_UNREADABLE;
            }
        },
        Err(_) => Experiment::default_criteria(),
    };
    let setup = match load_setup(&scene, a.robot.as_deref()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let choice = if a.perception == "truth" {
        PerceptionChoice::Truth
    } else if let Some(file) = a.perception.strip_prefix("scripted:") {
        match std::fs::read_to_string(file) {
            Ok(t) => match Scripted::from_json_str(&t) {
                Ok(_) => PerceptionChoice::Scripted(t),
                Err(e) => {
                    eprintln!("{file}: {e}");
                    return EXIT_UNREADABLE;
                }
            },
            Err(e) => {
                eprintln!("{file}: cannot read: {e}");
                return EXIT_UNREADABLE;
            }
        }
    } else if a.perception == "vlm" {
        let chosen = match super::provider::choose(a.provider.as_deref(), a.record.as_deref()) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("{e}");
                return EXIT_UNREADABLE;
            }
        };
        match crate::planner::load_prompts(a.prompts.as_deref(), Some(&a.scene)) {
            Ok(p) => PerceptionChoice::Vlm(chosen, p),
            Err(e) => {
                eprintln!("{e}");
                return EXIT_UNREADABLE;
            }
        }
    } else {
        eprintln!(
            "unknown perception '{}': use truth, scripted:FILE or vlm",
            a.perception
        );
        return EXIT_UNREADABLE;
    };
    if a.provider.is_some() && !matches!(choice, PerceptionChoice::Vlm(..)) {
        eprintln!("--provider applies to --perception vlm only");
        return EXIT_UNREADABLE;
    }
    if !(0.0..=1.0).contains(&a.misjudge) {
        eprintln!("--misjudge must be a probability between 0 and 1");
        return EXIT_UNREADABLE;
    }
    if a.misjudge > 0.0 && !matches!(choice, PerceptionChoice::Truth) {
        eprintln!("--misjudge applies to the ground-truth perception only");
        return EXIT_UNREADABLE;
    }
    let findings = verify(&loaded.tree, &scene.actions, &scene.environment);
    let valid = !findings.iter().any(|f| f.severity == Severity::Error);
    for f in &findings {
        eprintln!("{}:{f}", a.tree.display());
    }
    let trials = a.trials.max(1);
    let jobs = if a.jobs == 0 {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    } else {
        a.jobs
    }
    .min(trials);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Result<TrialResult, String>>> = Mutex::new(Vec::new());
    let progress = std::io::stderr().is_terminal() && !a.json;
    let keep_trace = a.trace.is_some();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                // One renderer per worker thread, opened on its first visual check.
                let mut evaluator: Option<VlmEvaluator> = None;
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= trials {
                        break;
                    }
                    let seed = a.seed.wrapping_add(k as u64);
                    let perception: Box<dyn Perception> = match &choice {
                        PerceptionChoice::Truth if a.misjudge > 0.0 => {
                            Box::new(Misjudging::new(a.misjudge, seed ^ 0x5eed_cafe))
                        }
                        PerceptionChoice::Truth => Box::new(GroundTruth),
                        PerceptionChoice::Scripted(t) => {
                            Box::new(Scripted::from_json_str(t).expect("checked above"))
                        }
                        PerceptionChoice::Vlm(c, _) => {
                            Box::new(Deferred::new(format!("vlm:{}", c.model)))
                        }
                    };
                    let mut answer = |run: &mut SimRun| -> Result<bool, String> {
                        let PerceptionChoice::Vlm(c, prompts) = &choice else {
                            return Ok(false);
                        };
                        if evaluator.is_none() {
                            evaluator =
                                Some(VlmEvaluator::new(c.provider.clone(), prompts.clone())?);
                        }
                        match evaluator.as_mut() {
                            Some(e) => e.answer(run),
                            None => Ok(false),
                        }
                    };
                    let r = run_trial_with(
                        &setup,
                        &loaded.tree,
                        valid,
                        &experiment,
                        perception,
                        (k + 1, seed),
                        &crate::sim::Limits {
                            max_ticks: a.max_ticks,
                            max_sim_time: a.max_sim_time,
                            max_model_calls: a.max_model_calls,
                        },
                        keep_trace,
                        &mut answer,
                    );
                    results.lock().expect("no poisoned lock").push(r);
                    let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                    if progress {
                        let width = 30;
                        let filled = d * width / trials;
                        eprint!(
                            "\r[{}{}] {d}/{trials} trials",
                            "#".repeat(filled),
                            ".".repeat(width - filled)
                        );
                        let _ = std::io::stderr().flush();
                    }
                }
            });
        }
    });
    if let PerceptionChoice::Vlm(c, _) = &choice {
        match c.save_recording() {
            Ok(Some(m)) => eprintln!("{m}"),
            Ok(None) => {}
            Err(e) => eprintln!("{e}"),
        }
    }
    if progress {
        eprintln!();
    }
    let mut results = results.into_inner().expect("no poisoned lock");
    let mut ok = Vec::new();
    for r in results.drain(..) {
        match r {
            Ok(t) => ok.push(t),
            Err(e) => {
                eprintln!("cannot run the tree in this scene: {e}");
                return EXIT_UNREADABLE;
            }
        }
    }
    ok.sort_by_key(|t| t.trial);
    if let Some(path) = &a.trace {
        let text: String = ok.iter().filter_map(|t| t.trace.clone()).collect();
        if let Err(e) = crate::scene::write_atomic(path, text.as_bytes()) {
            eprintln!("{}: cannot write: {e}", path.display());
            return EXIT_UNREADABLE;
        }
    }
    let all = ok.iter().all(TrialResult::all_met);
    if a.json {
        let t = totals(&experiment, &ok);
        let out = serde_json::json!({
            "scene": scene.name,
            "tree": a.tree.display().to_string(),
            "perception": a.perception,
            "misjudge": a.misjudge,
            "trials": ok.iter().map(|r| r.to_json(&experiment)).collect::<Vec<_>>(),
            "totals": experiment.criteria.iter().zip(&t).map(|(c, k)| (c.name.clone(), serde_json::json!(format!("{k}/{}", ok.len())))).collect::<serde_json::Map<_, _>>(),
            "success": all,
        });
        println!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    } else {
        println!(
            "scene {} · tree {} · perception {}{} · {} trial(s) on {jobs} thread(s)\n",
            scene.name,
            a.tree.display(),
            a.perception,
            if a.misjudge > 0.0 {
                format!(" (misjudge {})", a.misjudge)
            } else {
                String::new()
            },
            ok.len()
        );
        print!("{}", table(&experiment, &ok));
    }
    if all {
        EXIT_OK
    } else {
        EXIT_FINDINGS
    }
}
