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
