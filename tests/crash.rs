//! Sessions survive crashes: the real app (headless, driven like a user through egui_kittest) edits its
//! tree in a child process that is killed with SIGKILL at random moments; after each kill the session
//! file still parses (saves are write, fsync, rename: never truncated), and the restarted app finds every
//! edit older than the autosave interval.
//!
//! The child is this same test binary running the ignored test [`crash_child_edits_until_killed`]; it
//! does nothing on its own (it is a process the parent test starts and kills), hence `#[ignore]`.

use bt_builder::ui::{BtApp, StartOptions};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The autosave interval of the app (seconds of app time), see `BtApp::autosave`.
const AUTOSAVE_INTERVAL: f64 = 2.0;

fn tree_with(i: u64) -> String {
    format!("root {{\n    sequence {{\n        wait [{i}]\n    }}\n}}\n")
}

fn marker(text: &str) -> Option<u64> {
    let rest = text.split("wait [").nth(1)?;
    rest.split(']').next()?.trim().parse().ok()
}

#[test]
#[ignore = "a child process of sessions_survive_sigkill_at_random_moments, killed by it"]
fn crash_child_edits_until_killed() {
    let log_path = std::env::var("BT_CRASH_LOG").expect("started by the parent test");
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .unwrap();
    let mut h = Harness::builder()
        .with_size([1400.0, 900.0])
        .build_eframe(|cc| BtApp::new(cc, StartOptions::default()));
    h.run_steps(2);
    let restored = marker(&h.state().document().text).unwrap_or(0);
    writeln!(log, "restored {restored}").unwrap();
    let mut i = restored + 1;
    loop {
        let old = h.state().document().text.clone();
        let new = tree_with(i);
        // Logged before the edit: an autosave may write it before the kill cuts the "edit" line.
        writeln!(log, "begin {i}").unwrap();
        h.get_by_value(&old).focus();
        h.run_steps(1);
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
        h.run_steps(1);
        h.get_by_value(&old).type_text(&new);
        h.run_steps(1);
        assert_eq!(h.state().document().text, new, "the edit landed");
        let t = h.ctx.input(|inp| inp.time);
        writeln!(log, "edit {i} {t}").unwrap();
        for _ in 0..15 {
            h.step();
        }
        let t = h.ctx.input(|inp| inp.time);
        writeln!(log, "time {t}").unwrap();
        i += 1;
    }
}

/// Starts the child on `session`, lets it edit for `run` of wall time after its first edit, kills it
/// with SIGKILL.
fn run_child_and_kill(session: &Path, log: &Path, run: Duration) {
    let exe = std::env::current_exe().unwrap();
    let mut child = Command::new(exe)
        .args([
            "--exact",
            "crash::crash_child_edits_until_killed",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("BT_BUILDER_SESSION", session)
        .env("BT_CRASH_LOG", log)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The run is timed from the child's first edit, so a slow start (a loaded CI machine) does not
    // eat into it; the start itself gets a generous limit.
    let started = Instant::now();
    let mut start: Option<Instant> = None;
    loop {
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the child ended by itself: {status}");
        }
        match start {
            None if std::fs::read_to_string(log).is_ok_and(|t| t.contains("\nedit ")) => {
                start = Some(Instant::now());
            }
            None if started.elapsed() > Duration::from_secs(120) => {
                let _ = child.kill();
                panic!("the child made no edit within 120 s");
            }
            Some(s) if s.elapsed() >= run => break,
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
}

#[test]
fn sessions_survive_sigkill_at_random_moments() {
    let dir = std::env::temp_dir().join(format!("bt-crash-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let session = dir.join("session.json");
    // Kill moments from a seeded generator: random, and the same on every run of the test.
    let mut rng = bt_builder::exec::SplitMix64::new(0x5e55_10a5);
    let mut checked_edits = 0;
    let mut last_saved: Option<u64> = None;
    for cycle in 0..4 {
        let log = dir.join(format!("log-{cycle}.txt"));
        let run = Duration::from_millis(2_500 + (rng.next_f64() * 4_000.0) as u64);
        run_child_and_kill(&session, &log, run);
        let text = std::fs::read_to_string(&log).unwrap();
        let mut restored = None;
        let mut edits: Vec<(u64, f64)> = Vec::new();
        let mut begun = 0u64;
        let mut last_time = 0.0f64;
        for line in text.lines() {
            let w: Vec<&str> = line.split_whitespace().collect();
            match w.as_slice() {
                ["restored", k] => restored = k.parse::<u64>().ok(),
                ["begin", i] => begun = begun.max(i.parse().unwrap_or(0)),
                ["edit", i, t] => {
                    let t: f64 = t.parse().unwrap();
                    edits.push((i.parse().unwrap(), t));
                    last_time = last_time.max(t);
                }
                ["time", t] => last_time = last_time.max(t.parse().unwrap()),
                _ => {} // a line cut by the kill
            }
        }
        // The restarted app found what the last session file held.
        assert_eq!(
            restored,
            Some(last_saved.unwrap_or(0)),
            "cycle {cycle}: the app restored the saved session"
        );
        assert!(!edits.is_empty(), "cycle {cycle}: the child made edits");
        // The file is whole (the kill may have landed mid-save) and holds every old-enough edit.
        let saved = std::fs::read_to_string(&session).expect("a session file exists");
        let v: serde_json::Value = serde_json::from_str(&saved)
            .unwrap_or_else(|e| panic!("cycle {cycle}: the session file is damaged: {e}"));
        let k = marker(v["tree_text"].as_str().unwrap_or("")).unwrap_or(0);
        let old_enough: Vec<u64> = edits
            .iter()
            .filter(|(_, t)| *t <= last_time - AUTOSAVE_INTERVAL - 0.1)
            .map(|(i, _)| *i)
            .collect();
        if let Some(&newest_old) = old_enough.iter().max() {
            assert!(
                k >= newest_old,
                "cycle {cycle}: edit {newest_old} is older than the autosave interval but the session has only edit {k}"
            );
            checked_edits += old_enough.len();
        }
        assert!(
            k <= begun.max(last_saved.unwrap_or(0)),
            "cycle {cycle}: the session holds edit {k}, which was never begun (last begun: {begun})"
        );
        last_saved = Some(k);
    }
    assert!(
        checked_edits >= 4,
        "enough edits were old enough to check: {checked_edits}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
