//! `bt-builder run`: trials of a tree in the simulated scene, judged on the scene's criteria, in parallel.

use super::{load, EXIT_FINDINGS, EXIT_OK, EXIT_UNREADABLE};
use crate::render::{encode_png, OffscreenRenderer};
use crate::scene::{Scene, Severity};
use crate::sim::{
    run_trial_observed, table, totals, Experiment, Perception, PerceptionSpec, Setup, SimRun,
    TrialResult,
};
use crate::sim::{Evidence, Judgement, PendingQuestion, PERSON};
use crate::verify::verify;
use crate::vision::VlmEvaluator;
use std::io::BufRead;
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
    /// `truth`, `misjudge:P`, `scripted:FILE`, `vlm` or `ask` (see [`PerceptionSpec::parse`]).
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
    /// Where to write each trial as a BehaviorTree.CPP `.btlog` (trial k of several: NAME-k.btlog).
    pub btlog: Option<PathBuf>,
    /// Serve the run over the Groot2 protocol at `PORT` or `HOST:PORT` (one trial only).
    pub serve_groot2: Option<String>,
    /// Pace the run so simulated time passes as fast as wall-clock time.
    pub realtime: bool,
    /// With `serve_groot2`: seconds to go on serving after the run ends.
    pub serve_linger: f64,
    /// With `serve_groot2`: wait at most this many seconds for a client to start recording before the run
    /// starts.
    pub serve_wait: f64,
}

/// What answers from outside need besides the evaluator: the model and its prompts for `vlm`.
enum Outside {
    None,
    Vlm(super::provider::Chosen, crate::planner::PromptSet),
    Ask,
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
    let spec = match PerceptionSpec::parse(&a.perception).and_then(|s| s.with_misjudge(a.misjudge))
    {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_UNREADABLE;
        }
    };
    let (spec, outside) = match spec {
        PerceptionSpec::Vlm(_) => {
            let chosen = match super::provider::choose(a.provider.as_deref(), a.record.as_deref()) {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("{e}");
                    return EXIT_UNREADABLE;
                }
            };
            match crate::planner::load_prompts(a.prompts.as_deref(), Some(&a.scene)) {
                Ok(p) => (
                    PerceptionSpec::Vlm(Some(chosen.model.clone())),
                    Outside::Vlm(chosen, p),
                ),
                Err(e) => {
                    eprintln!("{e}");
                    return EXIT_UNREADABLE;
                }
            }
        }
        PerceptionSpec::Ask => (PerceptionSpec::Ask, Outside::Ask),
        other => (other, Outside::None),
    };
    if a.provider.is_some() && !matches!(outside, Outside::Vlm(..)) {
        eprintln!("--provider applies to --perception vlm only");
        return EXIT_UNREADABLE;
    }
    let findings = verify(&loaded.tree, &scene.actions, &scene.environment);
    let valid = !findings.iter().any(|f| f.severity == Severity::Error);
    for f in &findings {
        eprintln!("{}:{f}", a.tree.display());
    }
    // --btlog needs a BT.CPP export of the tree: refused before any trial runs, as `convert` refuses it.
    let layout = match &a.btlog {
        Some(path) => match btlog_layout(&loaded.tree, &scene) {
            Ok(l) => Some(l),
            Err(e) => {
                eprintln!("{}: --btlog {}: {e}", a.tree.display(), path.display());
                return EXIT_FINDINGS;
            }
        },
        None => None,
    };
    let trials = a.trials.max(1);
    let served = match &a.serve_groot2 {
        Some(addr) => {
            if trials != 1 {
                eprintln!("--serve-groot2 serves one run: use --trials 1");
                return EXIT_UNREADABLE;
            }
            match serve_groot2(addr, &loaded.tree, &scene) {
                Ok(s) => Some(s),
                Err(e) => {
                    eprintln!("--serve-groot2 {addr}: {e}");
                    return EXIT_UNREADABLE;
                }
            }
        }
        None => None,
    };
    for (name, v) in [
        ("--serve-linger", a.serve_linger),
        ("--serve-wait", a.serve_wait),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            eprintln!("{name} must be a non-negative number of seconds");
            return EXIT_UNREADABLE;
        }
    }
    if let Some((server, _)) = &served {
        if a.serve_wait > 0.0 {
            let waited =
                server.wait_for_recording(std::time::Duration::from_secs_f64(a.serve_wait));
            eprintln!(
                "groot2: {}",
                if waited {
                    "a client is recording; starting the run"
                } else {
                    "no client started recording in time; starting the run"
                }
            );
        }
    }
    // One person answers one question at a time.
    let jobs = if matches!(outside, Outside::Ask) {
        1
    } else if a.jobs == 0 {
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
    let keep_trace = a.trace.is_some() || a.btlog.is_some();
    let person_gone = std::sync::atomic::AtomicBool::new(false);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                // One renderer per worker thread, opened on its first visual check.
                let mut evaluator: Option<VlmEvaluator> = None;
                // The head-camera image for a person answering in the terminal, opened on first use.
                let mut ask_renderer: Option<Result<OffscreenRenderer, String>> = None;
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= trials || person_gone.load(Ordering::SeqCst) {
                        break;
                    }
                    let seed = a.seed.wrapping_add(k as u64);
                    let perception: Box<dyn Perception> = spec.build(&setup.env, seed);
                    let mut answer = |run: &mut SimRun| -> Result<bool, String> {
                        match &outside {
                            Outside::None => Ok(false),
                            Outside::Ask => {
                                let r = answer_in_terminal(run, &mut ask_renderer);
                                if r.is_err() {
                                    person_gone.store(true, Ordering::SeqCst);
                                }
                                r
                            }
                            Outside::Vlm(c, prompts) => {
                                if evaluator.is_none() {
                                    evaluator = Some(VlmEvaluator::new(
                                        c.provider.clone(),
                                        prompts.clone(),
                                    )?);
                                }
                                match evaluator.as_mut() {
                                    Some(e) => e.answer(run),
                                    None => Ok(false),
                                }
                            }
                        }
                    };
                    // The Groot2 view of the run and the pacing, after every tick.
                    let started = std::time::Instant::now();
                    let mut sent = 0usize;
                    let mut observe = |run: &SimRun| {
                        if let Some((server, map)) = &served {
                            let events = run.exec_events();
                            if events.len() > sent {
                                server.update(&map.changes(&events[sent..]));
                                sent = events.len();
                            }
                        }
                        if a.realtime {
                            let due = std::time::Duration::from_secs_f64(run.world().time.max(0.0));
                            let spent = started.elapsed();
                            if due > spent {
                                std::thread::sleep(due - spent);
                            }
                        }
                    };
                    let r = run_trial_observed(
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
                        &mut observe,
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
    if let Outside::Vlm(c, _) = &outside {
        match c.save_recording() {
            Ok(Some(m)) => eprintln!("{m}"),
            Ok(None) => {}
            Err(e) => eprintln!("{e}"),
        }
    }
    if progress {
        eprintln!();
    }
    if let Some((server, _)) = served {
        if a.serve_linger > 0.0 {
            eprintln!(
                "groot2: the run ended; serving it at {} for {} s more",
                server.address(),
                a.serve_linger
            );
            std::thread::sleep(std::time::Duration::from_secs_f64(a.serve_linger));
        }
        server.stop();
    }
    let mut results = results.into_inner().expect("no poisoned lock");
    if person_gone.load(Ordering::SeqCst) {
        // The person stopped answering (standard input closed or unreadable): say so and stop.
        let why = results
            .iter()
            .filter_map(|r| r.as_ref().ok().and_then(|t| t.note.clone()))
            .find(|n| n.contains(NO_ANSWER))
            .unwrap_or_else(|| NO_ANSWER.to_string());
        eprintln!("--perception ask: {why}");
        return EXIT_UNREADABLE;
    }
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
    // The runs' notes (situation values not used, and what was done instead), each once.
    let mut said = std::collections::BTreeSet::new();
    for n in ok.iter().flat_map(|t| &t.notes) {
        if said.insert(n.as_str()) {
            eprintln!("note: {n}");
        }
    }
    if let Some(path) = &a.trace {
        let text: String = ok.iter().filter_map(|t| t.trace.clone()).collect();
        if let Err(e) = crate::scene::write_atomic(path, text.as_bytes()) {
            eprintln!("{}: cannot write: {e}", path.display());
            return EXIT_UNREADABLE;
        }
    }
    if let (Some(path), Some(layout)) = (&a.btlog, &layout) {
        for t in &ok {
            let file = btlog_path(path, t.trial, ok.len());
            let written = trial_btlog(layout, t.trace.as_deref().unwrap_or("")).and_then(|bytes| {
                crate::scene::write_atomic(&file, &bytes).map_err(|e| format!("cannot write: {e}"))
            });
            if let Err(e) = written {
                eprintln!("{}: {e}", file.display());
                return EXIT_UNREADABLE;
            }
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

/// The `.btlog` file of trial `trial` (1-based) of `trials`: `path` itself for one trial, else `NAME-k.EXT`.
fn btlog_path(path: &Path, trial: usize, trials: usize) -> PathBuf {
    if trials <= 1 {
        return path.to_path_buf();
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}-{trial}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{trial}"),
    };
    path.with_file_name(name)
}

/// The layout of `tree` for `--btlog`: BT.CPP ports named after the scene's action definitions.
fn btlog_layout(
    tree: &crate::tree::Tree,
    scene: &Scene,
) -> Result<crate::btlog::LogLayout, String> {
    let ports = |leaf: &str| -> Option<Vec<String>> {
        let d = scene.actions.get(leaf)?;
        Some(d.args.iter().map(|a| a.name.clone()).collect())
    };
    let opts = crate::format::btcpp::ExportOptions {
        port_names: Some(&ports),
        ..Default::default()
    };
    crate::btlog::LogLayout::new(tree, &opts)
}

/// Starts the Groot2 server for a run of `tree`: the BT.CPP export (ports named after the scene's action
/// definitions) annotated with uids, matched with the executor's instances.
fn serve_groot2(
    addr: &str,
    tree: &crate::tree::Tree,
    scene: &Scene,
) -> Result<(crate::groot2::ServerHandle, crate::groot2::ServedRun), String> {
    let exec = crate::exec::Executor::new(tree, crate::exec::Options::seeded(1))
        .map_err(|e| e.message.clone())?;
    let ports = |leaf: &str| -> Option<Vec<String>> {
        let d = scene.actions.get(leaf)?;
        Some(d.args.iter().map(|a| a.name.clone()).collect())
    };
    let opts = crate::format::btcpp::ExportOptions {
        port_names: Some(&ports),
        ..Default::default()
    };
    let map = crate::groot2::ServedRun::new(tree, &exec, &opts)?;
    let server = crate::groot2::Groot2Server::start(addr, &map.xml)?;
    eprintln!(
        "groot2: serving the run at {} (PUB on port {})",
        server.address(),
        server.port() + 1
    );
    Ok((server, map))
}

/// One trial's run trace (JSON lines) as a `.btlog`: the executor's events, times in simulated seconds,
/// the first timestamp now.
fn trial_btlog(layout: &crate::btlog::LogLayout, trace: &str) -> Result<Vec<u8>, String> {
    let mut events = Vec::new();
    for line in trace.lines() {
        let v: serde_json::Value = match serde_json::from_str(line) {
            Ok(v) => v,
            Err(_) => continue,
        };
        if v["type"] == "event" {
            let e: crate::exec::Event = serde_json::from_value(v)
                .map_err(|e| format!("a trace event does not read back: {e}"))?;
            events.push(e);
        }
    }
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64);
    layout.write_events(&events, crate::sim::TICK_DT, now)
}

/// The start of the error when the person answering in the terminal is gone (standard input closed).
pub const NO_ANSWER: &str = "standard input closed before the visual check was answered";

/// Asks the person at the terminal the visual check `run` waits on: the question on standard error, the
/// head camera's view saved as a PNG beside it, y/n from standard input. `Err` when standard input is
/// closed or unreadable, so a run without a person stops with a reason instead of hanging.
fn answer_in_terminal(
    run: &mut SimRun,
    renderer: &mut Option<Result<OffscreenRenderer, String>>,
) -> Result<bool, String> {
    let Some(pending) = run.waiting().cloned() else {
        return Ok(false);
    };
    let renderer = renderer.get_or_insert_with(|| {
        OffscreenRenderer::new().map_err(|e| format!("no renderer for the camera image: {e}"))
    });
    let (png, seen) = match renderer {
        Ok(r) => match camera_png(r, &pending) {
            Ok(png) => {
                let path = std::env::temp_dir().join(format!(
                    "bt-builder-ask-{}-{:.1}.png",
                    std::process::id(),
                    pending.time
                ));
                match crate::scene::write_atomic(&path, &png) {
                    Ok(()) => (png, format!("head camera: {}", path.display())),
                    Err(e) => (png, format!("head camera image not saved: {e}")),
                }
            }
            Err(e) => (Vec::new(), e),
        },
        Err(e) => (Vec::new(), e.clone()),
    };
    let stdin = std::io::stdin();
    let (judgement, reply) =
        ask_person(&pending, &seen, &mut stdin.lock(), &mut std::io::stderr())?;
    let evidence = Evidence {
        image_png: png,
        prompt: pending.question.text.clone(),
        reply,
        model: PERSON.into(),
    };
    Ok(run.answer(judgement, Some(evidence)))
}

fn camera_png(r: &mut OffscreenRenderer, p: &PendingQuestion) -> Result<Vec<u8>, String> {
    let (w, h) = (640, 480);
    let rgba = r
        .render(&p.scene, &p.camera, w, h)
        .map_err(|e| format!("rendering the head camera: {e}"))?;
    encode_png(w, h, &rgba).map_err(|e| format!("encoding the camera image: {e}"))
}

/// Asks one visual check on `out` and reads y/n from `input` until it gets one; returns the judgement and
/// the answer as typed. `Err` at the end of input.
pub fn ask_person(
    p: &PendingQuestion,
    seen: &str,
    input: &mut dyn BufRead,
    out: &mut dyn Write,
) -> Result<(Judgement, String), String> {
    let q = p.question.text.trim();
    let _ = writeln!(
        out,
        "\nVisual check at {:.1} s: \"{q}\"\n  ({seen})",
        p.time
    );
    loop {
        let _ = write!(out, "  Is it true? [y/n] ");
        let _ = out.flush();
        let mut line = String::new();
        match input.read_line(&mut line) {
            Ok(0) => return Err(format!("{NO_ANSWER}: \"{q}\"")),
            Ok(_) => {}
            Err(e) => return Err(format!("{NO_ANSWER}: \"{q}\" (reading it failed: {e})")),
        }
        let typed = line.trim().to_lowercase();
        match typed.as_str() {
            "y" | "yes" | "true" => {
                return Ok((Judgement::Yes("a person answered yes".into()), typed));
            }
            "n" | "no" | "false" => {
                return Ok((Judgement::No("a person answered no".into()), typed));
            }
            _ => {
                let _ = writeln!(out, "  Please answer y or n.");
            }
        }
    }
}
