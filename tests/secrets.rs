//! Secrets: with marker keys in the environment and in the app's settings, planning and visual checks run
//! (the CLI and the app, against the local test server), then every file the program wrote — the session
//! and its autosave, recordings, traces, trees, anything under its HOME — and everything it printed is
//! searched: the markers never appear, while the server did receive them (so the search is not vacuous).
//!
//! The app part runs in a child process (the ignored test [`secrets_child_app`]) so its HOME and session
//! variables do not leak into the other tests.

use super::support::app::{app_on_server, choose_vlm_perception, send_chat};
use super::support::openai_server::{Reply, TestServer};
use bt_builder::ui::{BtApp, ChatEntry, StartOptions};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const ENV_MARKER: &str = "sk-ENVMARKER-0c7a3e91";
const TYPED_MARKER: &str = "sk-TYPEDMARKER-5b21f0d4";

const PLAN: &str = "```python\n{\"MAIN_SEQUENCE\": 'action [PickUp, \"cup\", \"table\", \"table_area\"]\naction [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]', \"ULTIMATE_GOAL\": \"there are no cups on the table\", \"WHERE_TO_CHECK_GOAL\": \"table_area\"}\n```";

fn server() -> TestServer {
    TestServer::start(|req, _| {
        if req.body_text().contains("data:image/png;base64,") {
            Reply::completion(r#"{"answer": "yes", "reason": "the table looks clear"}"#)
        } else {
            Reply::completion(PLAN)
        }
    })
}

/// Every file under `dir`, recursively.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out
}

fn assert_clean(dir: &Path, outputs: &str, markers: &[&str]) -> usize {
    let all = files(dir);
    for f in &all {
        let bytes = std::fs::read(f).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        for m in markers {
            assert!(!text.contains(m), "{} holds the key {m}", f.display());
        }
    }
    for m in markers {
        assert!(!outputs.contains(m), "the program printed the key {m}");
    }
    all.len()
}

fn bin(home: &Path, server: &TestServer) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bt-builder"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("HOME", home)
        .env("XDG_DATA_HOME", home.join("data"))
        .env("BT_BUILDER_SESSION", home.join("session.json"))
        .env("OPENAI_API_KEY", ENV_MARKER)
        .env("OPENAI_BASE_URL", server.url())
        .env("RUST_LOG", "trace");
    c
}

#[test]
fn the_cli_never_writes_or_prints_the_key() {
    let home = std::env::temp_dir().join(format!("bt-secrets-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&home);
    std::fs::create_dir_all(&home).unwrap();
    let s = server();
    let tree = home.join("tree.mdsl");
    let mut printed = String::new();
    let mut run = |args: &[&str]| {
        let o = bin(&home, &s).args(args).output().unwrap();
        printed.push_str(&String::from_utf8_lossy(&o.stdout));
        printed.push_str(&String::from_utf8_lossy(&o.stderr));
        // `run` exits 1 when a criterion is missed (the test model says yes to everything); never 2.
        assert!(
            matches!(o.status.code(), Some(0 | 1)),
            "{args:?}: {printed}"
        );
    };
    let p = |x: &Path| x.to_str().unwrap().to_string();
    run(&[
        "plan",
        "--scene",
        "scenes/cafe",
        "--instruction",
        "throw away the cup",
        "-o",
        &p(&tree),
        "--record",
        &p(&home.join("plan-recording.json")),
    ]);
    run(&[
        "run",
        "--scene",
        "scenes/cafe",
        "--tree",
        &p(&tree),
        "--perception",
        "vlm",
        "--trace",
        &p(&home.join("trace.jsonl")),
        "--record",
        &p(&home.join("run-recording.json")),
        "--json",
    ]);
    let n = assert_clean(&home, &printed, &[ENV_MARKER]);
    assert!(n >= 4, "tree, trace and two recordings were written: {n}");
    let auth: Vec<String> = s
        .requests()
        .iter()
        .filter_map(|r| r.header("authorization").map(str::to_string))
        .collect();
    assert!(auth.len() >= 2, "planning and a visual check were asked");
    assert!(auth.iter().all(|a| a == &format!("Bearer {ENV_MARKER}")));
    let _ = std::fs::remove_dir_all(&home);
}

#[test]
#[ignore = "a child process of the_app_never_writes_the_key; it needs its own HOME and session"]
fn secrets_child_app() {
    let url = std::env::var("BT_SECRETS_SERVER").expect("started by the parent test");
    let mut h = app_on_server(StartOptions::default(), &url);
    h.state_mut()
        .send(bt_builder::appcore::Command::SetApiKey(TYPED_MARKER.into()))
        .unwrap();
    h.state_mut()
        .send(bt_builder::appcore::Command::SetRecording(true))
        .unwrap();
    send_chat(&mut h, "throw away the cup");
    let wait = |h: &mut Harness<'static, BtApp>, what: &dyn Fn(&[ChatEntry]) -> bool| {
        for _ in 0..1000 {
            h.step();
            if what(h.state().chat_entries()) {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!("stuck: {:?}", h.state().chat_entries());
    };
    wait(&mut h, &|e| {
        e.iter().any(|x| matches!(x, ChatEntry::Accepted { .. }))
    });
    choose_vlm_perception(&mut h);
    h.get_by_label("▶ Play").click();
    wait(&mut h, &|e| {
        e.iter().any(|x| matches!(x, ChatEntry::Visual { .. }))
    });
    // Past the autosave interval, so the session (chat, versions, settings) is written.
    for _ in 0..400 {
        h.step();
    }
    let session = std::env::var("BT_BUILDER_SESSION").unwrap();
    let text = std::fs::read_to_string(&session).expect("the session was autosaved");
    assert!(
        text.contains("throw away the cup"),
        "the chat is in the session"
    );
    let rec = h.state().core().chat().recording().unwrap();
    rec.save(Path::new(&session).with_file_name("app-recording.json"))
        .unwrap();
}

#[test]
fn the_app_never_writes_the_key() {
    let home = std::env::temp_dir().join(format!("bt-secrets-app-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&home);
    std::fs::create_dir_all(&home).unwrap();
    let s = server();
    let o = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "secrets::secrets_child_app",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("HOME", &home)
        .env("XDG_DATA_HOME", home.join("data"))
        .env("BT_BUILDER_SESSION", home.join("session.json"))
        .env("OPENAI_API_KEY", ENV_MARKER)
        .env("BT_SECRETS_SERVER", s.url())
        .output()
        .unwrap();
    let printed = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "the app child failed: {printed}");
    assert!(printed.contains("1 passed"), "{printed}");
    let n = assert_clean(&home, &printed, &[ENV_MARKER, TYPED_MARKER]);
    assert!(n >= 2, "the session and a recording were written: {n}");
    let auth: Vec<String> = s
        .requests()
        .iter()
        .filter_map(|r| r.header("authorization").map(str::to_string))
        .collect();
    assert!(
        auth.len() >= 2,
        "planning and a visual check were asked: {auth:?}"
    );
    assert!(
        auth.iter().all(|a| a == &format!("Bearer {TYPED_MARKER}")),
        "the key typed in Settings wins over the environment's: {auth:?}"
    );
    let _ = std::fs::remove_dir_all(&home);
}
