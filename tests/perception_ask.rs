//! A person as the perception (issue 12, part 4): in the app each visual check pauses the run and shows
//! the question with the head-camera image and Yes / No; on the command line `--perception ask` asks on
//! the terminal, and a closed standard input is an error, not a hang.

use super::support::app::{app_on_server, no_session};
use super::support::openai_server::{Reply, TestServer};
use bt_builder::exec::State;
use bt_builder::sim::Judgement;
use bt_builder::ui::{BtApp, StartOptions};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A tree file with one goal check at the table.
fn goal_tree(tag: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("bt-ask-{tag}-{}.mdsl", std::process::id()));
    std::fs::write(
        &p,
        "root {\n    action [GoalCheck, \"the table is clear of cups\", \"table_area\"]\n}\n",
    )
    .unwrap();
    p
}

/// Runs `bt-builder run --perception ask` on the goal tree with `input` on standard input (closed after
/// it), within 120 s; returns the exit code, standard error and the trace.
fn run_cli(tag: &str, input: Option<&str>) -> (Option<i32>, String, String) {
    let tree = goal_tree(tag);
    let trace = std::env::temp_dir().join(format!("bt-ask-{tag}-{}.jsonl", std::process::id()));
    let _ = std::fs::remove_file(&trace);
    let mut child = Command::new(env!("CARGO_BIN_EXE_bt-builder"))
        .current_dir(root())
        .args([
            "run",
            "--scene",
            "scenes/cafe",
            "--perception",
            "ask",
            "--tree",
        ])
        .arg(&tree)
        .arg("--trace")
        .arg(&trace)
        .stdin(if input.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    if let Some(text) = input {
        let mut stdin = child.stdin.take().unwrap();
        stdin.write_all(text.as_bytes()).unwrap();
        // Dropping it closes standard input.
    }
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("bt-builder run --perception ask hangs");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    (
        out.status.code(),
        err,
        std::fs::read_to_string(&trace).unwrap_or_default(),
    )
}

/// The root's final state in a trace, lower case.
fn end_root(trace: &str) -> String {
    trace
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .find(|v| v["type"] == "end")
        .map(|v| v["root"].to_string().to_lowercase())
        .unwrap_or_default()
}

#[test]
fn the_terminal_asks_and_the_answer_goes_into_the_trace_as_the_persons() {
    let (code, err, trace) = run_cli("no", Some("maybe\nn\n"));
    assert!(
        err.contains("\"the table is clear of cups\""),
        "the question is printed: {err}"
    );
    assert!(
        err.contains("Please answer y or n"),
        "a wrong answer is asked again: {err}"
    );
    assert_eq!(code, Some(1), "the goal check said no: {err}");
    let line = trace
        .lines()
        .find(|l| l.contains("\"type\":\"vlm\""))
        .unwrap_or_else(|| panic!("no answer in the trace: {trace}"));
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    assert_eq!(v["model"], "person", "{v}");
    assert_eq!(v["answer"], "no");
    assert_eq!(v["question"], "the table is clear of cups");
    assert!(end_root(&trace).contains("failed"), "{trace}");
    let (code, err, trace) = run_cli("yes", Some("y\n"));
    // The tree succeeds; the cafe's criteria (cups in the trash can) are not met, so the status is 1.
    assert_eq!(code, Some(1), "{err}");
    assert!(trace.contains("\"answer\":\"yes\""), "{trace}");
    assert!(
        end_root(&trace).contains("succeeded"),
        "yes ends the tree: {trace}"
    );
}

#[test]
fn a_closed_standard_input_is_a_clear_error_not_a_hang() {
    let (code, err, _) = run_cli("closed", None);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains(
            "--perception ask: standard input closed before the visual check was answered"
        ),
        "{err}"
    );
}

#[test]
fn in_the_app_ask_me_pauses_the_run_shows_the_question_and_takes_yes() {
    // Any request to the model would be a failure: the person answers.
    let server =
        TestServer::start(|_, _| Reply::completion("{\"answer\": \"no\", \"reason\": \"x\"}"));
    let start = StartOptions {
        tree: Some(goal_tree("app")),
        ..no_session()
    };
    let mut h: Harness<'static, BtApp> = app_on_server(start, &server.url());
    h.get_by_value("ground truth").click();
    h.run_steps(2);
    h.get_by_label("ask me").click();
    h.run_steps(2);
    h.get_by_label("▶ Play").click();
    let mut asked = false;
    for _ in 0..600 {
        h.step();
        if h.query_by_label("Yes").is_some() {
            asked = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(asked, "the question window appears");
    h.get_by_label("“the table is clear of cups”");
    // Nothing moves while the person thinks.
    let t = h.state().run_state().unwrap().run.world().time;
    for _ in 0..20 {
        h.step();
    }
    let run = h.state().run_state().unwrap();
    assert_eq!(run.run.world().time, t, "the run waits for the answer");
    assert!(run.run.waiting().is_some());
    // The image is rendered on a worker thread; wait for it, then answer.
    for _ in 0..400 {
        h.step();
        if h.state()
            .run_state()
            .unwrap()
            .person
            .as_ref()
            .is_some_and(|p| p.picture.is_some())
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    h.get_by_label("Yes").click();
    for _ in 0..200 {
        h.step();
        if h.state().run_state().is_some_and(|r| r.finished()) {
            break;
        }
    }
    let run = h.state().run_state().unwrap();
    assert_eq!(
        run.root(),
        State::Succeeded,
        "the person's yes ends the tree"
    );
    let records = run.run.visual_records();
    assert_eq!(records.len(), 1);
    assert!(matches!(records[0].judgement, Judgement::Yes(_)));
    let ev = records[0].evidence.as_ref().unwrap();
    assert_eq!(ev.model, "person");
    assert_eq!(ev.prompt, "the table is clear of cups");
    let trace = run.run.trace_jsonl(serde_json::json!({}));
    assert!(trace.contains("\"model\":\"person\""), "{trace}");
    assert!(server.requests().is_empty(), "no model was asked");
}
