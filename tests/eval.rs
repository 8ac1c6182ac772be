//! `bt-builder eval`: suites, variations, planning and visual answers from a scripted local model,
//! failure classes, resume after a kill, shard + merge, determinism, compare.

use crate::support::openai_server::{Reply, Request, TestServer};
use bt_builder::eval::record::{Answer, FailureClass, TrialRecord};
use bt_builder::eval::{
    draw, report, run_suite, stats, store, EvalOptions, ModelSource, Suite, Variations,
};
use bt_builder::model::{Endpoint, Provider, Recording};
use bt_builder::scene::Scene;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bt-eval-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A suite file written into `dir`, its paths pointing at the repository's scenes.
fn suite_in(dir: &Path, text: &str) -> Suite {
    let text = text.replace("ROOT", &root().display().to_string());
    let p = dir.join("suite.toml");
    std::fs::write(&p, text).unwrap();
    Suite::load(&p).unwrap()
}

/// The shipped example reply for the cafe task (a right plan).
fn right_plan() -> String {
    let rec = Recording::load(root().join("scenes/cafe/replays/clear_cups.json")).unwrap();
    rec.exchanges[0].reply.text.clone()
}

fn quiet(_: usize, _: usize) {}

#[test]
fn shipped_suites_parse_with_enough_wordings() {
    let paper = Suite::load(&root().join("suites/paper.toml")).unwrap();
    assert_eq!(paper.cases.len(), 1);
    assert_eq!(paper.cases[0].trials, 10);
    assert_eq!(paper.cases[0].perception, "vlm");
    for name in ["cups", "coffee", "wipe", "cookies"] {
        let s = Suite::load(&root().join(format!("suites/{name}.toml"))).unwrap();
        assert!(s.cases.len() >= 10, "{name}: {} cases", s.cases.len());
        let mut seen = std::collections::HashSet::new();
        for c in &s.cases {
            assert!(
                seen.insert(c.instruction.clone()),
                "{name}: repeated wording"
            );
            assert!(
                c.scene.join("environment.json").is_file(),
                "{name}: {:?}",
                c.scene
            );
            if name != "cups" {
                // Planned with the one general node set of Table IV, as the paper did.
                assert!(
                    c.actions
                        .as_ref()
                        .is_some_and(|a| a.ends_with("assets/actions/cafe_general.json5")),
                    "{name}/{}",
                    c.name
                );
            }
            // The variations draw in the scene they are declared for.
            let scene = Scene::load_dir(&c.scene).unwrap();
            draw(&scene.environment, &c.variations, 7).unwrap();
        }
    }
}

#[test]
fn bad_suites_are_refused_with_the_reason() {
    let dir = temp_dir("bad");
    let cases = [
        ("name = 'x'\n", "no [[case]]"),
        (
            "[[case]]\nname='a'\nscene='s'\ninstruction='i'\nperception='telepathy'\n",
            "unknown perception",
        ),
        (
            "[[case]]\nname='a b'\nscene='s'\ninstruction='i'\n",
            "case name",
        ),
        (
            "[[case]]\nname='a'\nscene='s'\ninstruction='i'\ncolour='red'\n",
            "colour",
        ),
        (
            "[[case]]\nname='a'\nscene='s'\ninstruction='i'\n[case.variations]\ncount=[0,9]\n",
            "count",
        ),
        (
            "[[case]]\nname='a'\nscene='s'\ninstruction='i'\n[[case]]\nname='a'\nscene='s'\ninstruction='j'\n",
            "earlier case",
        ),
    ];
    for (text, want) in cases {
        let e = Suite::from_toml_str(text, &dir, "t").unwrap_err();
        assert!(e.contains(want), "{text:?}: {e}");
    }
}

#[test]
fn variations_repeat_for_a_seed_and_differ_between_trials() {
    let scene = Scene::load_dir(root().join("scenes/cafe")).unwrap();
    let v: Variations = toml::from_str(
        "object = 'cup'\ncount = [1, 4]\nliquid = 'random'\npositions = 0.04\nstain_strength = [0.1, 1.0]\nstain_colors = ['#5c3a1e', '#3b2a20']\nlight = true\ncamera_jitter = { position = 0.02, degrees = 2.0 }\n",
    )
    .unwrap();
    let a = draw(&scene.environment, &v, 11).unwrap();
    let b = draw(&scene.environment, &v, 11).unwrap();
    assert_eq!(
        a.environment.to_json_string(),
        b.environment.to_json_string()
    );
    assert_eq!(a.summary, b.summary);
    let mut counts = std::collections::BTreeSet::new();
    let mut distinct = std::collections::BTreeSet::new();
    for seed in 1..40 {
        let d = draw(&scene.environment, &v, seed).unwrap();
        let n = d.summary["count"].as_u64().unwrap() as usize;
        assert!((1..=4).contains(&n));
        let cups = d
            .environment
            .instance_names()
            .iter()
            .filter(|i| d.environment.instance_type(i) == Some("cup"))
            .count();
        assert_eq!(cups, n, "{}", d.summary);
        // Every cup stands on the table's top, apart from the others.
        let sim = d.environment.sim().unwrap();
        let pos: Vec<[f64; 3]> = d
            .environment
            .instance_names()
            .iter()
            .filter_map(|i| sim.instance(i)?.body.position)
            .collect();
        for (i, p) in pos.iter().enumerate() {
            assert!(
                p[0] > 0.55 && p[0] < 1.15 && p[1] > -0.3 && p[1] < 0.7,
                "{p:?}"
            );
            for q in &pos[i + 1..] {
                assert!(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() > 0.08);
            }
        }
        counts.insert(n);
        distinct.insert(d.summary.to_string());
    }
    assert_eq!(counts.len(), 4, "every count from 1 to 4 is drawn");
    assert_eq!(distinct.len(), 39, "different trials draw differently");
}

/// A scripted model, played by the local OpenAI-compatible server: per trial (trials run one after
/// another), a plan (right, unreadable, or naming an unknown node) and answers to the visual checks.
struct Script {
    /// Per trial: the plan's kind and the answers to "the cup contains liquid", in order.
    trials: Vec<(&'static str, Vec<bool>)>,
    trial: AtomicUsize,
    liquid: AtomicUsize,
    goal: AtomicUsize,
    log: Mutex<Vec<String>>,
}

fn answer(yes: bool) -> Reply {
    Reply::completion(&format!(
        "{{\"answer\": \"{}\", \"reason\": \"scripted\"}}",
        if yes { "yes" } else { "no" }
    ))
}

impl Script {
    fn reply(&self, req: &Request) -> Reply {
        let text = req.last_message_text();
        let plan = right_plan();
        if text.contains("The instruction:") {
            let t = self.trial.fetch_add(1, Ordering::SeqCst);
            self.liquid.store(0, Ordering::SeqCst);
            self.goal.store(0, Ordering::SeqCst);
            self.log.lock().unwrap().push(format!("plan {t}"));
            return match self.trials[t % self.trials.len()].0 {
                "right" => Reply::completion(&plan),
                "unreadable" => Reply::completion("I am not sure what a behavior tree is."),
                "unknown_node" => Reply::completion(&plan.replace("ThrowAway", "Teleport")),
                other => panic!("{other}"),
            };
        }
        let t = self.trial.load(Ordering::SeqCst).saturating_sub(1);
        if text.contains("there are no cups on the table") {
            // Two cups: the goal holds at the third check of a trial (before, after one, after two).
            let g = self.goal.fetch_add(1, Ordering::SeqCst);
            return answer(g >= 2);
        }
        if text.contains("the cup contains liquid") {
            let i = self.liquid.fetch_add(1, Ordering::SeqCst);
            let list = &self.trials[t % self.trials.len()].1;
            return answer(list[i.min(list.len() - 1)]);
        }
        if text.contains("the cup is empty") {
            return answer(true);
        }
        Reply::error(400, "unexpected request")
    }
}

#[test]
fn a_scripted_model_gives_the_numbers_the_script_implies() {
    // Both cups hold coffee in every trial (liquid_probability = 1), so a right answer to "the cup
    // contains liquid" is always yes.
    let script = Arc::new(Script {
        trials: vec![
            ("right", vec![true, true]),
            ("unreadable", vec![]),
            ("right", vec![true, false]),
            ("unknown_node", vec![]),
            ("right", vec![true, true]),
        ],
        trial: AtomicUsize::new(0),
        liquid: AtomicUsize::new(0),
        goal: AtomicUsize::new(0),
        log: Mutex::new(Vec::new()),
    });
    let s2 = script.clone();
    let server = TestServer::start(move |req, _| s2.reply(req));
    let dir = temp_dir("scripted");
    let suite = suite_in(
        &dir,
        "name = 'scripted'\nseed = 5\n[variations]\nobject = 'cup'\nliquid = 'random'\nliquid_probability = 1.0\n\
         [[case]]\nname = 'cafe'\nscene = 'ROOT/scenes/cafe'\ntrials = 5\nperception = 'vlm'\n\
         instruction = 'Throw away all cups on the table. If a cup has liquid in it, pour the liquid into the bucket first.'\n",
    );
    let provider = Arc::new(Provider::openai(Endpoint::new(
        &server.url(),
        "test-model",
        None,
    )));
    let out = dir.join("run");
    let mut opts = EvalOptions::new(&out);
    opts.jobs = 1;
    let src = ModelSource::Provider {
        provider,
        model: "test-model".into(),
    };
    let o = run_suite(&suite, &opts, &src, &quiet).unwrap();
    assert!(o.errors.is_empty(), "{:?}", o.errors);
    assert_eq!(o.ran, 5);
    store::write_outputs(&out, &o.info, &o.records).unwrap();
    let r = &o.records;
    let classes: Vec<Option<FailureClass>> = r.iter().map(|t| t.failure).collect();
    assert_eq!(
        classes,
        vec![
            None,
            Some(FailureClass::NoTree),
            Some(FailureClass::PerceptionMisjudged),
            Some(FailureClass::VerifierErrors),
            None
        ],
        "{:#?}",
        r.iter().map(|t| (&t.note, &t.checks)).collect::<Vec<_>>()
    );
    let valid: Vec<bool> = r.iter().map(|t| t.valid_tree).collect();
    assert_eq!(valid, vec![true, false, true, false, true]);
    // Trial 3: the second cup was judged empty, so it went to the trash with its coffee.
    assert!(!r[2].criteria["Correct branching"]);
    assert!(r[2].criteria["All cups in the trash bin"]);
    // Model calls: a plan, three goal checks and two liquid checks, plus "the cup is empty" after a
    // "no" when the plan has that check as its else case.
    let has_empty = right_plan().contains("the cup is empty");
    let e = u64::from(has_empty);
    let calls: Vec<u64> = r.iter().map(|t| t.model_calls).collect();
    assert_eq!(calls, vec![6, 1, 6 + e, 1, 6]);
    assert_eq!(server.count(), 20 + e as usize);
    // Every VLM answer has the ground truth of the same claim and the image the model saw.
    let sums = stats::summaries(&o.info, r);
    let cafe = &sums[0];
    let rate = |n: &str| {
        cafe.criteria
            .iter()
            .find(|(m, _)| m == n)
            .map(|(_, r)| (r.k, r.n))
            .unwrap()
    };
    assert_eq!(rate("Generating a valid BT"), (3, 5));
    assert_eq!(rate("Correct branching"), (2, 5));
    assert_eq!(rate("All cups in the trash bin"), (3, 5));
    assert_eq!((cafe.success.k, cafe.success.n), (2, 5));
    let conf = stats::confusion(r);
    let liquid = conf["liquid"];
    assert_eq!((liquid.yes_yes, liquid.no_yes, liquid.yes_no), (5, 1, 0));
    if has_empty {
        let empty = conf["emptiness"];
        assert_eq!((empty.yes_no, empty.yes_yes), (1, 0));
    }
    let goal = conf["on/in"];
    assert_eq!(
        (goal.no_no, goal.yes_yes, goal.yes_no, goal.no_yes),
        (6, 3, 0, 0)
    );
    for c in r.iter().flat_map(|t| &t.checks) {
        let img = out.join(c.image.as_ref().expect("a VLM check keeps its image"));
        assert!(std::fs::read(&img).unwrap().starts_with(b"\x89PNG"));
    }
    // The files: results.json rows, CSV, and a report with the numbers and the misjudged images.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["trials"].as_array().unwrap().len(), 5);
    assert_eq!(json["trials"][1]["failure"], "no_tree");
    assert_eq!(json["trials"][0]["model_calls"], 6);
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 6);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<td>2/5</td>"), "success rate in the report");
    assert!(html.contains(&format!("Misjudged checks ({})", 1 + e)));
    assert!(html.contains("data:image/png;base64,"));
    assert!(html.contains("<svg"));
    // Each trial recorded its exchanges: the whole run replays offline, trial by trial, to the same results.
    let replayed = dir.join("replayed");
    let mut ropts = EvalOptions::new(&replayed);
    ropts.jobs = 2;
    let o2 = run_suite(
        &suite,
        &ropts,
        &ModelSource::ReplayRun { dir: out.clone() },
        &quiet,
    )
    .unwrap();
    assert!(o2.errors.is_empty(), "{:?}", o2.errors);
    let strip = |v: &[TrialRecord]| {
        v.iter()
            .map(|t| (t.trial, t.failure, t.criteria.clone(), t.model_calls))
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(&o2.records), strip(r));
    assert_eq!(
        server.count(),
        20 + e as usize,
        "the replay asked no server"
    );
    for t in r {
        for ex in &t.exchanges {
            let s = serde_json::to_string(&ex.request).unwrap();
            assert!(!s.to_lowercase().contains("authorization"));
        }
    }
}

fn truth_suite(dir: &Path, trials: usize) -> Suite {
    suite_in(
        dir,
        &format!(
            "name = 'truth'\nseed = 3\nperception = 'truth'\n\
             [[case]]\nname = 'cafe'\nscene = 'ROOT/scenes/cafe'\ntrials = {trials}\ntree = 'ROOT/scenes/cafe/trees/clear_cups.mdsl'\n\
             instruction = 'Throw away all cups on the table.'\n\
             [case.variations]\nobject = 'cup'\ncount = [1, 3]\nliquid = 'random'\npositions = 0.03\n\
             [[case]]\nname = 'cafe_plain'\nscene = 'ROOT/scenes/cafe'\ntrials = 2\n\
             tree = 'ROOT/scenes/cafe/trees/clear_cups.mdsl'\ninstruction = 'Throw away all cups on the table.'\n\
             [[case]]\nname = 'cafe_misjudge'\nscene = 'ROOT/scenes/cafe'\ntrials = 2\nperception = 'misjudge:1.0'\n\
             tree = 'ROOT/scenes/cafe/trees/clear_cups.mdsl'\ninstruction = 'Throw away all cups on the table.'\n"
        ),
    )
}

#[test]
fn same_seed_same_results_and_shards_merge_into_the_whole_run() {
    let dir = temp_dir("shards");
    let suite = truth_suite(&dir, 4);
    let run = |out: &Path, shard: Option<(usize, usize)>| {
        let mut o = EvalOptions::new(out);
        o.shard = shard;
        let r = run_suite(&suite, &o, &ModelSource::None, &quiet).unwrap();
        assert!(r.errors.is_empty(), "{:?}", r.errors);
        store::write_outputs(out, &r.info, &r.records).unwrap();
        r
    };
    let whole = run(&dir.join("whole"), None);
    assert_eq!(whole.records.len(), 8);
    // In the scene as authored, ground truth clears the table; misjudging the stained empty cup breaks the
    // branching and is classed as perception, measured against the truth.
    for r in &whole.records {
        match r.case.as_str() {
            "cafe_plain" => assert!(r.success, "{r:?}"),
            "cafe_misjudge" => {
                assert_eq!(r.failure, Some(FailureClass::PerceptionMisjudged), "{r:?}");
                assert!(r
                    .checks
                    .iter()
                    .any(|c| c.answer == Answer::Yes && c.truth == Answer::No));
            }
            _ => assert!(r.variation["count"]
                .as_u64()
                .is_some_and(|n| (1..=3).contains(&n))),
        }
    }
    let seeds: Vec<u64> = whole.records.iter().map(|r| r.seed).collect();
    assert_eq!(seeds, vec![3, 4, 5, 6, 3, 4, 3, 4]);
    let read = |d: &str| std::fs::read_to_string(dir.join(d).join("results.json")).unwrap();
    run(&dir.join("again"), None);
    assert_eq!(read("whole"), read("again"), "same seed, same results.json");
    let a = run(&dir.join("s0"), Some((0, 2)));
    let b = run(&dir.join("s1"), Some((1, 2)));
    assert_eq!(a.records.len() + b.records.len(), 8);
    store::merge(&[dir.join("s0"), dir.join("s1")], &dir.join("merged")).unwrap();
    assert_eq!(
        read("whole"),
        read("merged"),
        "shard + merge = the whole run"
    );
    // A rerun of the same command finds every trial done.
    let again = run_suite(
        &suite,
        &EvalOptions::new(dir.join("whole")),
        &ModelSource::None,
        &quiet,
    )
    .unwrap();
    assert_eq!((again.ran, again.skipped), (0, 8));
    // Folders of another suite are not merged.
    let other = dir.join("other");
    let mut o = EvalOptions::new(&other);
    o.seed = Some(99);
    run_suite(&suite, &o, &ModelSource::None, &quiet).unwrap();
    let e = store::merge(&[dir.join("s0"), other], &dir.join("bad")).unwrap_err();
    assert!(e.contains("another suite"), "{e}");
}

#[test]
fn a_killed_run_resumes_to_the_same_results() {
    let dir = temp_dir("resume");
    let plan = right_plan();
    let server = TestServer::start(move |req, _| {
        if req.last_message_text().contains("The instruction:") {
            Reply::completion(&plan)
        } else {
            Reply::error(400, "only plans are asked in this test")
        }
    });
    let suite_text = "name = 'resume'\nseed = 8\nperception = 'truth'\n[variations]\nobject = 'cup'\npositions = 0.03\nliquid = 'shuffle'\n\
        [[case]]\nname = 'cafe'\nscene = 'ROOT/scenes/cafe'\ntrials = 6\n\
        instruction = 'Throw away all cups on the table. If a cup has liquid in it, pour the liquid into the bucket first.'\n"
        .replace("ROOT", &root().display().to_string());
    std::fs::write(dir.join("suite.toml"), suite_text).unwrap();
    let eval = |out: &str| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_bt-builder"));
        c.current_dir(&dir)
            .args([
                "eval",
                "suite.toml",
                "--out",
                out,
                "--provider",
                "openai",
                "--jobs",
                "1",
            ])
            .env("OPENAI_BASE_URL", server.url())
            .env("BT_BUILDER_MODEL", "test-model")
            .env_remove("OPENAI_API_KEY");
        c
    };
    // Kill the run once two trials are stored.
    let mut child = eval("killed")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let trials = dir.join("killed/trials/cafe");
    let stored = || {
        std::fs::read_dir(&trials)
            .map(|d| {
                d.flatten()
                    .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
                    .count()
            })
            .unwrap_or(0)
    };
    let start = std::time::Instant::now();
    loop {
        let n = stored();
        if n >= 2 || start.elapsed().as_secs() > 300 {
            break;
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    let stored = stored();
    assert!(stored >= 2);
    let resumed = eval("killed").output().unwrap();
    let text = String::from_utf8_lossy(&resumed.stdout).to_string();
    // 0 when every trial met every criterion, 1 when one missed (the variations move the cups).
    assert!(
        matches!(resumed.status.code(), Some(0 | 1)),
        "{text}{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert!(
        text.contains(&format!(
            "{} trial(s) run, {stored} already done",
            6 - stored
        )),
        "{text}"
    );
    let whole = eval("whole").output().unwrap();
    assert_eq!(whole.status.code(), resumed.status.code());
    let read = |d: &str| std::fs::read_to_string(dir.join(d).join("results.json")).unwrap();
    assert_eq!(read("killed"), read("whole"));
    // compare: the same numbers, no difference marked.
    let cmp = Command::new(env!("CARGO_BIN_EXE_bt-builder"))
        .current_dir(&dir)
        .args(["eval", "compare", "killed", "whole"])
        .output()
        .unwrap();
    let t = String::from_utf8_lossy(&cmp.stdout);
    assert_eq!(cmp.status.code(), Some(0), "{t}");
    assert!(
        t.contains("cafe / Correct branching") && t.contains("0 difference(s)"),
        "{t}"
    );
}

fn record(case: &str, trial: usize, ok: bool) -> TrialRecord {
    TrialRecord {
        case: case.into(),
        trial,
        seed: trial as u64,
        model: "m".into(),
        prompts_hash: String::new(),
        config_hash: String::new(),
        perception: "truth".into(),
        valid_tree: true,
        criteria: [("Done".to_string(), ok)].into_iter().collect(),
        criteria_order: vec!["Done".into()],
        success: ok,
        failure: (!ok).then_some(FailureClass::PhysicsFailed),
        ticks: 1,
        sim_time: 0.1,
        model_calls: 0,
        tokens: None,
        note: None,
        variation: serde_json::Value::Null,
        checks: Vec::new(),
        tree: None,
        exchanges: Vec::new(),
    }
}

#[test]
fn wilson_intervals_and_compare_marks_only_separated_rates() {
    let (lo, hi) = bt_builder::eval::wilson(8, 10);
    assert!(
        (lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3,
        "{lo} {hi}"
    );
    let (lo, hi) = bt_builder::eval::wilson(0, 10);
    assert!(lo == 0.0 && (hi - 0.2775).abs() < 1e-3);
    let info = bt_builder::eval::RunInfo {
        suite: "s".into(),
        description: String::new(),
        model: "m".into(),
        suite_hash: "h".into(),
        cases: vec![bt_builder::eval::record::CaseInfo {
            name: "c".into(),
            scene: "x".into(),
            instruction: "i".into(),
            criteria: vec!["Done".into()],
            trials: 10,
            perception: "truth".into(),
        }],
    };
    let all: Vec<TrialRecord> = (1..=10).map(|k| record("c", k, true)).collect();
    let none: Vec<TrialRecord> = (1..=10).map(|k| record("c", k, false)).collect();
    let most: Vec<TrialRecord> = (1..=10).map(|k| record("c", k, k != 3)).collect();
    let (t, n) = report::compare((&info, &all), (&info, &none), ("A", "B"));
    assert!(n >= 1 && t.contains('*'), "{t}");
    let (t, n) = report::compare((&info, &all), (&info, &most), ("A", "B"));
    assert_eq!(n, 0, "{t}");
}

#[test]
fn light_and_camera_jitter_change_what_the_vlm_is_shown() {
    use bt_builder::render::{Camera, Lighting};
    let scene = Scene::load_dir(root().join("scenes/cafe")).unwrap();
    let v: Variations =
        toml::from_str("light = true\ncamera_jitter = { position = 0.02, degrees = 2.0 }\n")
            .unwrap();
    let d = draw(&scene.environment, &v, 5).unwrap();
    // Render parameters only: the simulation block is untouched.
    assert_eq!(
        d.environment.to_json_string(),
        scene.environment.to_json_string()
    );
    let mut light = Lighting::default();
    let before = light.sun_direction;
    let cam0 = Camera::look_at([0.0, 0.0, 1.2].into(), [1.0, 0.0, 0.8].into());
    let mut cam = cam0;
    d.render.apply(&mut light, &mut cam);
    assert_ne!(light.sun_direction, before);
    assert!(light.sun_direction[2] < 0.0, "the sun shines down");
    let shift = (cam.eye - cam0.eye).norm();
    assert!(shift > 0.0 && shift <= 0.02 * 3f32.sqrt() + 1e-6, "{shift}");
    let (a, b) = (cam0.target - cam0.eye, cam.target - cam.eye);
    assert!((a.norm() - b.norm()).abs() < 1e-4);
    let angle = (a.dot(&b) / (a.norm() * b.norm()))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    assert!(angle > 0.0 && angle < 2.9, "{angle}");
    assert!(d.summary["light"]["elevation_deg"].as_f64().is_some());
}

/// A whole chat completion with this text and a `usage` of `tokens` in total.
fn completion_with_usage(text: &str, tokens: u64) -> Reply {
    Reply::json(
        200,
        serde_json::json!({
            "model": "test-model",
            "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
            "usage": {"prompt_tokens": tokens - 10, "completion_tokens": 10, "total_tokens": tokens}
        }),
    )
}

#[test]
fn tokens_are_summed_per_trial_and_the_token_budget_leaves_trials_for_later() {
    let dir = temp_dir("tokens");
    let plan = right_plan();
    let server = TestServer::start(move |req, _| {
        if req.last_message_text().contains("The instruction:") {
            completion_with_usage(&plan, 100)
        } else {
            Reply::error(400, "only plans are asked in this test")
        }
    });
    // The paper's placeholder for the node-definition file, in a prompts folder of ours.
    let prompts = dir.join("prompts");
    std::fs::create_dir_all(&prompts).unwrap();
    for e in std::fs::read_dir(root().join("prompts")).unwrap().flatten() {
        let text = std::fs::read_to_string(e.path()).unwrap();
        let text = text.replace("{{node_definitions}}", "{{node_definitions_file}}");
        std::fs::write(prompts.join(e.file_name()), text).unwrap();
    }
    // A case with its own actions file: the scene's with a comment line of ours on top.
    let own = dir.join("own_actions.json5");
    let scene_actions = std::fs::read_to_string(root().join("scenes/cafe/actions.json5")).unwrap();
    std::fs::write(&own, format!("// EVAL-TEST OWN NODE FILE\n{scene_actions}")).unwrap();
    let suite = suite_in(
        &dir,
        &format!(
            "name = 'tokens'\nseed = 3\nperception = 'truth'\n\
             [[case]]\nname = 'scene_file'\nscene = 'ROOT/scenes/cafe'\ntrials = 2\n\
             instruction = 'Throw away all cups on the table. If a cup has liquid in it, pour the liquid into the bucket first.'\n\
             [[case]]\nname = 'own_file'\nscene = 'ROOT/scenes/cafe'\ntrials = 1\nactions = '{}'\n\
             instruction = 'Throw away all cups on the table. If a cup has liquid in it, pour the liquid into the bucket first.'\n",
            own.display()
        ),
    );
    let provider = Arc::new(Provider::openai(Endpoint::new(
        &server.url(),
        "test-model",
        None,
    )));
    let src = ModelSource::Provider {
        provider,
        model: "test-model".into(),
    };
    let out = dir.join("run");
    let mut opts = EvalOptions::new(&out);
    opts.jobs = 1;
    opts.concurrency = 1;
    opts.prompts = Some(prompts.clone());
    opts.temperature = 0.7;
    opts.top_p = 0.9;
    // 100 tokens a plan: the first two trials start under 150, the third finds the budget used up.
    opts.max_total_tokens = Some(150);
    let o = run_suite(&suite, &opts, &src, &quiet).unwrap();
    assert!(o.errors.is_empty(), "{:?}", o.errors);
    assert_eq!((o.ran, o.left), (2, 1));
    assert_eq!(
        server.count(),
        2,
        "no call starts once the budget is used up"
    );
    let tokens: Vec<Option<u64>> = o.records.iter().map(|r| r.tokens).collect();
    assert_eq!(tokens, vec![Some(100), Some(100)]);
    store::write_outputs(&out, &o.info, &o.records).unwrap();
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert!(results.to_string().contains("\"tokens\":100"), "{results}");
    // The same run without the budget finishes the trial left, and only that one.
    opts.max_total_tokens = None;
    let o = run_suite(&suite, &opts, &src, &quiet).unwrap();
    assert_eq!((o.ran, o.skipped, o.left), (1, 2, 0));
    assert_eq!(server.count(), 3);
    // The plan requests: the sampling options, and NODE_DEFINITION_PLACEHOLDER as the raw file text (the
    // scene's for the first case, the case's own for the second).
    let text_of = |i: usize| {
        let calls = server.calls();
        let v = calls[i].json();
        assert_eq!(v["temperature"], serde_json::json!(0.7));
        assert_eq!(v["top_p"], serde_json::json!(0.9));
        v["messages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["content"].as_str().unwrap_or("").to_string())
            .collect::<Vec<_>>()
            .join("\n")
    };
    let first = text_of(0);
    assert!(first.contains(scene_actions.trim()), "{first}");
    assert!(!first.contains("EVAL-TEST OWN NODE FILE"));
    let third = text_of(2);
    assert!(third.contains("// EVAL-TEST OWN NODE FILE"), "{third}");
    // The command line: the same budget leaves a trial (exit 2, said on standard output).
    let eval = Command::new(env!("CARGO_BIN_EXE_bt-builder"))
        .current_dir(&dir)
        .args(["eval", "suite.toml", "--out", "cli", "--provider", "openai"])
        .args([
            "--jobs",
            "1",
            "--concurrency",
            "1",
            "--max-total-tokens",
            "150",
        ])
        .arg("--prompts")
        .arg(&prompts)
        .env("OPENAI_BASE_URL", server.url())
        .env("BT_BUILDER_MODEL", "test-model")
        .env_remove("OPENAI_API_KEY")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&eval.stdout);
    assert_eq!(eval.status.code(), Some(2), "{text}");
    assert!(
        text.contains("2 trial(s) run, 0 already done, 1 left by the run's budget"),
        "{text}"
    );
}

#[test]
fn eval_refuses_sampling_options_out_of_range() {
    let dir = temp_dir("sampling");
    std::fs::write(
        dir.join("suite.toml"),
        "name = 's'\n[[case]]\nname = 'c'\nscene = 'ROOT/scenes/cafe'\ninstruction = 'x'\n"
            .replace("ROOT", &root().display().to_string()),
    )
    .unwrap();
    for (opt, value) in [
        ("--top-p", "0"),
        ("--top-p", "1.5"),
        ("--temperature", "-1"),
    ] {
        let arg = format!("{opt}={value}");
        let o = Command::new(env!("CARGO_BIN_EXE_bt-builder"))
            .current_dir(&dir)
            .args(["eval", "suite.toml", "--out", "run", &arg])
            .env_remove("OPENAI_API_KEY")
            .env_remove("OPENAI_BASE_URL")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{opt} {value}: {err}");
        assert!(err.contains(opt), "{err}");
    }
}

#[test]
fn a_stopped_run_starts_no_trial_and_a_later_run_does_them() {
    let dir = temp_dir("stop");
    let suite = truth_suite(&dir, 2);
    let out = dir.join("out");
    let mut o = EvalOptions::new(&out);
    o.stop = Some(std::sync::Arc::new(std::sync::atomic::AtomicBool::new(
        true,
    )));
    let r = run_suite(&suite, &o, &ModelSource::None, &quiet).unwrap();
    assert_eq!((r.ran, r.left), (0, 6), "stopped before any trial");
    assert!(r.records.is_empty());
    o.stop = None;
    let r = run_suite(&suite, &o, &ModelSource::None, &quiet).unwrap();
    assert_eq!((r.ran, r.left, r.records.len()), (6, 0, 6));
}

#[test]
fn crowded_tables_of_three_and_four_cups_are_cleared_with_ground_truth() {
    // The cups suite's variations with the count fixed at 3 and at 4, eight seeds each, the shipped tree
    // and ground truth. These draws used to fail about a quarter of the time: cups drawn beyond the
    // right arm's reach from table_area ("target out of reach"), and cups 8.8 cm apart (centre to
    // centre) knocked over when a neighbour was grasped and lifted. Every one must now meet every
    // criterion, and the draws must keep the cups apart.
    let dir = temp_dir("crowded");
    let case = |name: &str, n: usize| {
        format!(
            "[[case]]\nname = '{name}'\nscene = 'ROOT/scenes/cafe'\ntrials = 8\n\
             tree = 'ROOT/scenes/cafe/trees/clear_cups.mdsl'\ninstruction = 'Throw away all cups on the table.'\n\
             [case.variations]\ncount = [{n}, {n}]\n"
        )
    };
    let suite = suite_in(
        &dir,
        &format!(
            "name = 'crowded'\nseed = 100\nperception = 'truth'\n\
             [variations]\nobject = 'cup'\nliquid = 'random'\nliquid_probability = 0.5\npositions = 0.04\n\
             stain_strength = [0.1, 1.0]\n{}{}",
            case("three_cups", 3),
            case("four_cups", 4)
        ),
    );
    let r = run_suite(
        &suite,
        &EvalOptions::new(dir.join("out")),
        &ModelSource::None,
        &quiet,
    )
    .unwrap();
    assert!(r.errors.is_empty(), "{:?}", r.errors);
    assert_eq!(r.records.len(), 16);
    let mut failed = Vec::new();
    for rec in &r.records {
        let n = if rec.case == "three_cups" { 3 } else { 4 };
        assert_eq!(rec.variation["count"], n, "{rec:?}");
        let pos: Vec<[f64; 2]> = rec.variation["positions"]
            .as_object()
            .unwrap()
            .values()
            .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
            .collect();
        assert_eq!(pos.len(), n);
        for (i, a) in pos.iter().enumerate() {
            for b in &pos[i + 1..] {
                let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                // 8 cm cups, at least MIN_GAP (5 cm) between their sides (positions are rounded to 0.1 mm).
                assert!(
                    d >= 0.08 + bt_builder::eval::MIN_GAP - 2e-4,
                    "{} trial {}: cups {d:.3} m apart",
                    rec.case,
                    rec.trial
                );
            }
        }
        if !rec.success {
            failed.push(format!(
                "{} trial {} (seed {}): {:?}, {:?}",
                rec.case, rec.trial, rec.seed, rec.failure, rec.criteria
            ));
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
