//! The app's "Evaluate" window: a tiny suite (a fixed tree on the cafe scene, truth perception) run in
//! the background from the window, its progress followed frame by frame, its results and summary shown.

use crate::support::app::{app_with, no_session};
use egui_kittest::kittest::Queryable;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn evaluate_window_runs_a_suite_in_the_background_and_shows_the_summary() {
    let dir = std::env::temp_dir().join(format!("bt-ui-eval-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let r = root().display().to_string();
    let suite = dir.join("tiny.toml");
    std::fs::write(
        &suite,
        format!(
            "name = 'tiny'\nseed = 5\nperception = 'truth'\n\
             [[case]]\nname = 'cafe'\nscene = '{r}/scenes/cafe'\ntrials = 3\n\
             tree = '{r}/scenes/cafe/trees/clear_cups.mdsl'\n\
             instruction = 'Throw away all cups on the table.'\n"
        ),
    )
    .unwrap();
    let out = dir.join("out");

    let mut h = app_with(no_session());
    h.run_steps(2);
    h.get_by_label("Evaluate…").click();
    h.run_steps(2);
    assert!(
        h.query_by_label("Run").is_some(),
        "the Evaluate window opened"
    );
    {
        let p = h.state_mut().eval_panel_mut();
        assert_eq!(p.perception, "truth", "truth perception by default");
        p.suite = suite.display().to_string();
        p.out = out.display().to_string();
        // Overrides the suite's 3 trials.
        p.trials = "2".into();
    }
    h.run_steps(1);
    h.get_by_label("Run").click();
    h.run_steps(1);
    let mut steps = 0;
    while h.state_mut().eval_panel_mut().running() {
        assert!(steps < 3000, "the evaluation did not finish in time");
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
        steps += 1;
    }
    h.run_steps(2);
    let p = h.state_mut().eval_panel_mut();
    assert_eq!(p.error, None);
    assert_eq!(p.progress, Some((2, 2)));
    let f = p.finished.clone().expect("a finished run");
    assert!(out.join("results.json").is_file());
    assert!(out.join("report.html").is_file());
    // The summary lists every criterion of the scene's experiment, then "All criteria".
    let exp: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("scenes/cafe/experiment.json")).unwrap(),
    )
    .unwrap();
    let mut expected: Vec<String> = exp["criteria"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect();
    expected.push("All criteria".into());
    assert_eq!(f.lines[0].0, "cafe");
    let shown: Vec<String> = f.lines[0].1.iter().map(|(n, _)| n.clone()).collect();
    assert_eq!(shown, expected);
    // The window shows each criterion with its k/N, and the report's path.
    for (name, rate) in &f.lines[0].1 {
        assert!(rate.contains("/2"), "{name}: {rate}");
        assert!(h.query_all_by_label(name).next().is_some(), "{name} shown");
        assert!(h.query_all_by_label(rate).next().is_some(), "{rate} shown");
    }
    assert!(h.query_by_label("2/2 trials").is_some(), "the progress bar");
    assert!(h.query_by_label("Open report").is_some());
    let report = out.join("report.html").display().to_string();
    assert!(
        h.query_by_label(&report).is_some(),
        "the report's path shown"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A reply as GPT-4o writes one for the cafe task: prose, then the dictionary in a fence.
const PLAN: &str = "I'll pick up each cup; when one has liquid I pour it into the bucket first.\n```python\n{\n    \"MAIN_SEQUENCE\": 'sequence {\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n        selector {\n            sequence {\n                condition [VisualCheck, \"the cup contains liquid\"]\n                action [PourIntoBucket, \"cup\", \"bucket\", \"bucket_area\"]\n                action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n            }\n            action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n        }\n    }',\n    \"ULTIMATE_GOAL\": \"there are no cups on the table\",\n    \"WHERE_TO_CHECK_GOAL\": \"table_area\"\n}\n```";

#[test]
fn evaluate_window_plans_every_trial_with_the_chats_model() {
    use crate::support::app::app_on_server;
    use crate::support::openai_server::{Reply, TestServer};
    let server = TestServer::start(|_, _| Reply::completion(PLAN));
    let dir = std::env::temp_dir().join(format!("bt-ui-eval-model-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let r = root().display().to_string();
    let suite = dir.join("planned.toml");
    std::fs::write(
        &suite,
        format!(
            "name = 'planned'\nseed = 2\nperception = 'truth'\n\
             [[case]]\nname = 'cafe'\nscene = '{r}/scenes/cafe'\ntrials = 2\n\
             instruction = 'Throw away all cups on the table; pour out any liquid first.'\n"
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let mut h = app_on_server(no_session(), &server.url());
    h.get_by_label("Evaluate…").click();
    h.run_steps(2);
    {
        let p = h.state_mut().eval_panel_mut();
        p.suite = suite.display().to_string();
        p.out = out.display().to_string();
    }
    h.run_steps(1);
    h.get_by_label_contains("plan each trial with the chat's model")
        .click();
    h.run_steps(1);
    assert!(h.state_mut().eval_panel_mut().use_model);
    h.get_by_label("Run").click();
    h.run_steps(1);
    let mut steps = 0;
    while h.state_mut().eval_panel_mut().running() {
        assert!(steps < 3000, "the evaluation did not finish in time");
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
        steps += 1;
    }
    h.run_steps(2);
    assert_eq!(h.state_mut().eval_panel_mut().error, None);
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let trials = results["trials"].as_array().expect("trials");
    assert_eq!(trials.len(), 2);
    for t in trials {
        assert_eq!(t["model"], "test-model", "{t}");
        assert_eq!(t["valid_tree"], true, "{t}");
        assert!(t["model_calls"].as_u64().unwrap_or(0) >= 1, "{t}");
    }
    // Each trial planned afresh: one plan request per trial at least.
    assert!(server.requests().len() >= 2, "{}", server.requests().len());
    let _ = std::fs::remove_dir_all(&dir);
}
