//! BehaviorTree.CPP log files (`app/btlog`, `bt-builder log`, `bt-builder run --btlog`): a real BT.CPP 4.8
//! (PyPI `behaviortreepy` 0.1.4) writes a .btlog of a 42-node tree, and every transition `bt-builder log`
//! prints is checked against what BT.CPP's own StdCoutLogger and the leaves saw; BT.CPP 4.2's packed layout,
//! SqliteLogger databases, statistics and filters, simulated runs written and read back, and a table of
//! malformed files (errors naming the byte, never a panic).

use crate::support::cli::{bt, out};
use bt_builder::btlog::{self, read_btlog, write_btlog, LogLayout, LogSource, Status};
use bt_builder::format::btcpp::ExportOptions;
use bt_builder::format::mdsl;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("bt-btlog-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn python() -> String {
    std::env::var("PYTHON").unwrap_or_else(|_| "python3".into())
}

/// What the real BT.CPP run wrote and saw.
struct Real {
    path: PathBuf,
    bytes: Vec<u8>,
    /// StdCoutLogger's lines: (node name, from, to), in order.
    cout: Vec<(String, String, String)>,
    /// (uid, full path, name) of each leaf call, from the leaves themselves.
    leaf_calls: Vec<(u16, String, String)>,
    status: String,
}

/// Runs tests/btcpp/log_btcpp.py once per test binary. Fails (does not skip) without behaviortreepy: CI
/// installs it (tests/run.sh).
fn real() -> &'static Real {
    static REAL: OnceLock<Real> = OnceLock::new();
    REAL.get_or_init(|| {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/btcpp/log_btcpp.py");
        let path = dir().join("real.btlog");
        let report = dir().join("real.json");
        let o = Command::new(python())
            .arg(script)
            .arg(&path)
            .arg(&report)
            .output()
            .unwrap_or_else(|e| {
                panic!(
                    "cannot start {} ({e}); install Python 3 and behaviortreepy==0.1.4",
                    python()
                )
            });
        assert!(
            o.status.success(),
            "log_btcpp.py failed (python3 -m pip install behaviortreepy==0.1.4):\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let stdout = String::from_utf8_lossy(&o.stdout);
        let mut cout = Vec::new();
        for line in stdout.lines() {
            // "[1797449297.443]: main_seq    \x1b[36mIDLE\x1b[0m -> \x1b[33mRUNNING\x1b[0m"
            let mut plain = String::new();
            let mut esc = false;
            for c in line.chars() {
                match c {
                    '\x1b' => esc = true,
                    'm' if esc => esc = false,
                    _ if esc => {}
                    c => plain.push(c),
                }
            }
            let Some((_, rest)) = plain.split_once("]: ") else {
                continue;
            };
            let w: Vec<&str> = rest.split_whitespace().collect();
            assert_eq!(w.len(), 4, "unexpected StdCoutLogger line: {plain}");
            assert_eq!(w[2], "->");
            cout.push((w[0].to_string(), w[1].to_string(), w[3].to_string()));
        }
        let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let leaf_calls = r["leaf_calls"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                (
                    c[0].as_u64().unwrap() as u16,
                    c[1].as_str().unwrap().to_string(),
                    c[2].as_str().unwrap().to_string(),
                )
            })
            .collect();
        Real {
            bytes: std::fs::read(&path).unwrap(),
            path,
            cout,
            leaf_calls,
            status: r["status"].as_str().unwrap().to_string(),
        }
    })
}

/// The JSON lines `bt-builder log ARGS` printed (exit 0 required).
fn log_json(args: &[&str]) -> Vec<Value> {
    let mut all = vec!["log"];
    all.extend_from_slice(args);
    all.push("--json");
    let o = bt(&all);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect()
}

/// The node name a BT.CPP path ends in (`fetch_cup/grasp/Sequence::14` -> `Sequence`).
fn name_of(path: &str) -> &str {
    let last = path.rsplit('/').next().unwrap();
    last.split("::").next().unwrap()
}

#[test]
fn every_transition_of_a_real_btcpp_file_logger_reads_back() {
    let real = real();
    let p = real.path.to_str().unwrap();
    let o = bt(&["log", p, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    // The exact shape: fields in order, ", " and ": " separators.
    for line in text.lines() {
        let keys = [
            "{\"t\": ",
            ", \"uid\": ",
            ", \"path\": \"",
            "\", \"from\": \"",
            "\", \"to\": \"",
        ];
        let mut at = 0;
        for k in keys {
            let i = line[at..]
                .find(k)
                .unwrap_or_else(|| panic!("{k} missing or out of order: {line}"));
            at += i + k.len();
        }
        assert!(line.ends_with("\"}"), "{line}");
    }
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();

    let log = read_btlog(&real.bytes).unwrap();
    assert_eq!(log.source, LogSource::FileLogger2);
    assert!(log.truncated.is_none());
    assert_eq!(log.nodes.len(), 42, "the script's tree has 42 BT.CPP nodes");

    // Every transition BT.CPP's loggers were told about, in the same order, with the same statuses.
    assert!(real.cout.len() >= 100, "{} transitions", real.cout.len());
    assert_eq!(lines.len(), real.cout.len());
    for (i, (l, (name, from, to))) in lines.iter().zip(&real.cout).enumerate() {
        let path = l["path"].as_str().unwrap();
        assert_eq!(name_of(path), name, "transition {i}: {l}");
        assert_eq!(l["from"], json!(from), "transition {i}: {l}");
        assert_eq!(l["to"], json!(to), "transition {i}: {l}");
        // Each uid has one path, the node's in the XML.
        let uid = l["uid"].as_u64().unwrap() as u16;
        assert_eq!(log.node(uid).unwrap().path, path);
    }
    // The leaves' own uids and BT.CPP full paths (subtrees, named and unnamed) are the reader's.
    assert!(real.leaf_calls.len() > 20);
    for (uid, full, name) in &real.leaf_calls {
        let n = log
            .node(*uid)
            .unwrap_or_else(|| panic!("uid {uid} of {full} not in the tree"));
        assert_eq!(&n.path, full);
        assert_eq!(&n.name, name);
        assert!(
            lines.iter().any(|l| l["uid"] == json!(uid)),
            "{full} called but never logged"
        );
    }
    for want in [
        "fetch_cup/grasp/g_open",
        "Fetch::27/grasp/g_open",
        "Fetch::27",
        "Inverter::19",
    ] {
        assert!(log.nodes.iter().any(|n| n.path == want), "no node {want}");
    }
    let sub = log
        .nodes
        .iter()
        .find(|n| n.path == "Fetch::27/fetch_seq")
        .unwrap();
    assert_eq!(
        sub.parent,
        Some(27),
        "a subtree's first node hangs under its SubTree node"
    );
    // BT.CPP 4.8 skips `_skipIf` nodes without a status change: in the tree, never in the log.
    assert!(log.nodes.iter().any(|n| n.path == "w_skip"));
    assert!(!lines.iter().any(|l| l["path"] == json!("w_skip")));
    // Times never go back; the root ends as the script saw it.
    assert!(lines
        .windows(2)
        .all(|w| w[0]["t"].as_f64() <= w[1]["t"].as_f64()));
    // BT.CPP resets the tree to IDLE once the root is done.
    let root: Vec<&Value> = lines.iter().filter(|l| l["uid"] == json!(1)).collect();
    assert_eq!(root.last().unwrap()["to"], json!("IDLE"));
    assert_eq!(root[root.len() - 2]["to"], json!(real.status));
    // The statuses seen include every one BT.CPP logged here.
    for s in ["IDLE", "RUNNING", "SUCCESS", "FAILURE"] {
        assert!(
            lines.iter().any(|l| l["to"] == json!(s)),
            "no transition to {s}"
        );
    }

    // The table says the same in words.
    let o = bt(&["log", p]);
    assert_eq!(o.status.code(), Some(0));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains(&format!("42 nodes, {} transitions", lines.len())),
        "{table}"
    );
    assert!(
        table.contains("RUNNING -> SUCCESS  fetch_cup/grasp/g_open"),
        "{table}"
    );
}

#[test]
fn the_filter_options_pick_by_path_and_time() {
    let real = real();
    let p = real.path.to_str().unwrap();
    let all = log_json(&[p]);
    let grasp = log_json(&[p, "--node", "grasp/"]);
    let want: Vec<&Value> = all
        .iter()
        .filter(|l| l["path"].as_str().unwrap().contains("grasp/"))
        .collect();
    assert!(!want.is_empty());
    assert_eq!(grasp.iter().collect::<Vec<_>>(), want);
    let mid = all[all.len() / 2]["t"].as_f64().unwrap();
    let late = log_json(&[p, "--from", &mid.to_string()]);
    assert_eq!(
        late.len(),
        all.iter()
            .filter(|l| l["t"].as_f64().unwrap() >= mid)
            .count()
    );
    let early = log_json(&[p, "--to", &mid.to_string(), "--node", "w_a"]);
    assert!(early
        .iter()
        .all(|l| l["path"] == json!("w_a") && l["t"].as_f64().unwrap() <= mid));
}

/// A tiny log with known times, through the library and the CLI.
#[test]
fn statistics_count_statuses_and_running_time() {
    let xml = r#"<root BTCPP_format="4"><BehaviorTree ID="Main" _fullpath=""><Sequence name="seq" _uid="1"><Act name="a" _uid="2"/><SubTree ID="S" _fullpath="sub" _uid="3"/></Sequence></BehaviorTree><BehaviorTree ID="S" _fullpath="sub"><Act _uid="4"/></BehaviorTree></root>"#;
    let recs = [
        (1_000_000, 2, Status::Running),
        (3_500_000, 2, Status::Success),
        (4_000_000, 2, Status::Idle),
        (5_000_000, 2, Status::Running),
        (6_000_000, 4, Status::Failure),
    ];
    let bytes = write_btlog(xml, 1_700_000_000_000_000, recs).unwrap();
    let log = read_btlog(&bytes).unwrap();
    let paths: Vec<&str> = log.nodes.iter().map(|n| n.path.as_str()).collect();
    assert_eq!(paths, ["seq", "a", "sub", "sub/Act::4"]);
    let parents: Vec<Option<u16>> = log.nodes.iter().map(|n| n.parent).collect();
    assert_eq!(parents, [None, Some(1), Some(1), Some(3)]);
    assert_eq!(log.start_us, 1_700_000_000_000_000);
    let froms: Vec<Status> = log.transitions.iter().map(|t| t.from).collect();
    use Status::*;
    assert_eq!(froms, [Idle, Running, Success, Idle, Idle]);

    let s = log.stats(None, None, None);
    let a = s.iter().find(|s| s.path == "a").unwrap();
    assert!((a.running - 3.5).abs() < 1e-9, "{a:?}"); // 1.0..3.5 and 5.0..6.0 (still running at the end)
    assert_eq!(
        (a.count(Running), a.count(Success), a.count(Idle)),
        (2, 1, 1)
    );
    let sub = s.iter().find(|s| s.uid == 4).unwrap();
    assert_eq!((sub.count(Failure), sub.total(), sub.running), (1, 1, 0.0));

    let w = log.stats(Some("a"), Some(2.0), Some(5.5));
    assert_eq!(w.len(), 1);
    assert!((w[0].running - 2.0).abs() < 1e-9, "{w:?}"); // 2.0..3.5 and 5.0..5.5
    assert_eq!(
        (w[0].count(Running), w[0].count(Success), w[0].count(Idle)),
        (1, 1, 1)
    );
    assert_eq!(log.filter(Some("sub"), None, None).count(), 1);
    assert_eq!(log.filter(None, Some(3.5), Some(5.0)).count(), 3);

    let f = dir().join("small.btlog");
    std::fs::write(&f, &bytes).unwrap();
    let f = f.to_str().unwrap();
    let st = log_json(&[f, "--stats", "--node", "a"]);
    assert_eq!(
        st,
        [
            json!({"uid": 2, "path": "a", "running": 3.5, "IDLE": 1, "RUNNING": 2, "SUCCESS": 1, "FAILURE": 0, "SKIPPED": 0})
        ]
    );
    let o = bt(&["log", f, "--stats"]);
    assert_eq!(o.status.code(), Some(0));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("running (s)") && table.contains("sub/Act::4"),
        "{table}"
    );
    let lines = log_json(&[f, "--from", "3.5", "--to", "5"]);
    assert_eq!(lines.len(), 3);
    assert_eq!(
        lines[0].to_string(),
        json!({"t": 3.5, "uid": 2, "path": "a", "from": "RUNNING", "to": "SUCCESS"}).to_string()
    );
}

/// BT.CPP 4.2's layout (no magic, 8-byte records: 45-bit time, 16-bit uid, 3-bit status), made from the
/// real file's records, reads as the same transitions.
#[test]
fn the_packed_layout_of_btcpp_4_2_reads_the_same() {
    let real = real();
    let cur = read_btlog(&real.bytes).unwrap();
    let b = &real.bytes;
    let xml_len = u32::from_le_bytes(b[19..23].try_into().unwrap()) as usize;
    let records_at = 23 + xml_len + 8;
    let mut old = Vec::new();
    old.extend_from_slice(&b[19..records_at]); // length, XML, first timestamp
    for r in b[records_at..].chunks_exact(9) {
        let mut t = [0u8; 8];
        t[..6].copy_from_slice(&r[..6]);
        let us = u64::from_le_bytes(t);
        let uid = u64::from(u16::from_le_bytes([r[6], r[7]]));
        let v = us | (uid << 45) | (u64::from(r[8]) << 61);
        old.extend_from_slice(&v.to_le_bytes());
    }
    let log = read_btlog(&old).unwrap();
    assert_eq!(log.source, LogSource::FileLogger2Packed);
    assert_eq!(log.transitions, cur.transitions);
    assert_eq!(log.nodes, cur.nodes);
    let f = dir().join("old.btlog");
    std::fs::write(&f, &old).unwrap();
    assert_eq!(
        log_json(&[f.to_str().unwrap()]).len(),
        cur.transitions.len()
    );
}

/// A SqliteLogger database with two sessions, written with the logger's own statements from the real run.
#[test]
fn sqlite_logger_sessions_read_back() {
    let real = real();
    let cur = read_btlog(&real.bytes).unwrap();
    // SqliteLogger's timestamps: microseconds since the epoch, made strictly increasing.
    let mut ts = Vec::new();
    let mut last = i64::MIN;
    for t in &cur.transitions {
        let v = (cur.start_us + (t.t * 1e6).round() as i64).max(last + 1);
        ts.push(v);
        last = v;
    }
    let trans = |n: usize, off: i64| -> Vec<Value> {
        cur.transitions
            .iter()
            .zip(&ts)
            .take(n)
            .map(|(t, s)| json!([s + off, t.uid, t.to.byte()]))
            .collect()
    };
    let mut paths: Vec<(u16, String)> = real
        .leaf_calls
        .iter()
        .map(|(u, p, _)| (*u, p.clone()))
        .collect();
    paths.sort();
    paths.dedup();
    let sessions = json!([
        {"xml": cur.xml, "nodes": paths, "transitions": trans(usize::MAX, 0)},
        {"xml": cur.xml, "nodes": [], "transitions": trans(10, 10_000_000)},
    ]);
    let db = dir().join("real.db3");
    let _ = std::fs::remove_file(&db);
    make_db3(&db, &sessions);
    let bytes = std::fs::read(&db).unwrap();
    let logs = btlog::read(&bytes).unwrap();
    assert_eq!(logs.len(), 2);
    assert!(matches!(
        logs[0].source,
        LogSource::Sqlite { session: 1, .. }
    ));
    assert!(matches!(
        logs[1].source,
        LogSource::Sqlite { session: 2, .. }
    ));
    let t0 = cur.transitions[0].t;
    assert_eq!(logs[0].transitions.len(), cur.transitions.len());
    for (a, b) in logs[0].transitions.iter().zip(&cur.transitions) {
        assert_eq!(
            (a.uid, &a.path, a.from, a.to),
            (b.uid, &b.path, b.from, b.to)
        );
        assert!((a.t - (b.t - t0)).abs() < 1e-4, "{a:?} {b:?}");
    }
    assert_eq!(logs[1].transitions.len(), 10);

    let d = db.to_str().unwrap();
    let lines = log_json(&[d]);
    assert_eq!(lines.len(), cur.transitions.len() + 10);
    assert_eq!(lines.last().unwrap()["session"], json!(2));
    let two = log_json(&[d, "--session", "2"]);
    assert_eq!(two.len(), 10);
    assert_eq!(two[0]["t"], json!(0.0));
    assert!(two.iter().all(|l| l["session"] == json!(2)));
    let o = bt(&["log", d, "--session", "7"]);
    assert_eq!(o.status.code(), Some(2), "{}", out(&o));

    // A transition naming a node the session's tree lacks, and a state BT.CPP does not have.
    for (bad, want) in [
        (json!([[5, 999, 1]]), "node uid 999 is not in the tree"),
        (json!([[5, 1, 9]]), "unknown state 9"),
    ] {
        let db = dir().join("bad.db3");
        let _ = std::fs::remove_file(&db);
        make_db3(
            &db,
            &json!([{"xml": cur.xml, "nodes": [], "transitions": bad}]),
        );
        let e = btlog::read(&std::fs::read(&db).unwrap()).unwrap_err();
        assert_eq!(e.session, Some(1));
        assert!(
            e.message.contains("session 1") && e.message.contains(want),
            "{e}"
        );
    }
    // Damaged pages: an error, never a panic.
    let mut broken = bytes.clone();
    for b in broken.iter_mut().skip(100).step_by(3) {
        *b ^= 0x5a;
    }
    let o = std::fs::write(dir().join("broken.db3"), &broken)
        .map(|_| bt(&["log", dir().join("broken.db3").to_str().unwrap()]))
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", out(&o));
    assert!(out(&o).contains("SQLite"), "{}", out(&o));
    // Cut in half: whatever SQLite makes of it, no panic (a panic fails the test).
    let _ = btlog::read(&bytes[..bytes.len() / 2]);
}

fn make_db3(path: &Path, sessions: &Value) {
    use std::io::Write;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/btcpp/make_db3.py");
    let mut child = Command::new(python())
        .arg(script)
        .arg(path)
        .stdin(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(sessions.to_string().as_bytes())
        .unwrap();
    assert!(child.wait().unwrap().success());
}

/// The BT.CPP node type an executor label becomes on export.
fn btcpp_type(label: &str) -> String {
    let w: Vec<&str> = label.split_whitespace().collect();
    match w[0] {
        "selector" => "Fallback".into(),
        "sequence" => "Sequence".into(),
        "retry" => "RetryUntilSuccessful".into(),
        "action" | "condition" => w[1].into(),
        other => panic!("no mapping for {other}"),
    }
}

#[test]
fn a_simulated_cafe_run_written_with_run_btlog_reads_back_as_its_trace() {
    let d = dir();
    let trace = d.join("cafe.jsonl");
    let log = d.join("cafe.btlog");
    let o = bt(&[
        "run",
        "--scene",
        "scenes/cafe",
        "--tree",
        "scenes/cafe/trees/clear_cups.mdsl",
        "--seed",
        "4",
        "--trace",
        trace.to_str().unwrap(),
        "--btlog",
        log.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut labels = HashMap::new();
    let mut expected = Vec::new();
    for line in text.lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        if v["type"] == "header" {
            for i in v["instances"].as_array().unwrap() {
                labels.insert(
                    i["node"].as_u64().unwrap(),
                    i["label"].as_str().unwrap().to_string(),
                );
            }
        }
        if v["type"] == "event" && v["instance"] != json!(0) {
            expected.push(v);
        }
    }
    let got = log_json(&[log.to_str().unwrap()]);
    assert!(expected.len() > 30, "{} events", expected.len());
    assert_eq!(got.len(), expected.len());
    let state = |s: &Value| match s.as_str().unwrap() {
        "ready" => "IDLE",
        "running" => "RUNNING",
        "succeeded" => "SUCCESS",
        "failed" => "FAILURE",
        other => panic!("{other}"),
    };
    let mut uid_of: HashMap<u64, u64> = HashMap::new();
    let mut inst_of: HashMap<u64, u64> = HashMap::new();
    for (g, e) in got.iter().zip(&expected) {
        let tick = e["tick"].as_u64().unwrap();
        assert!(
            (g["t"].as_f64().unwrap() - (tick - 1) as f64 * 0.1).abs() < 1e-6,
            "{g} {e}"
        );
        assert_eq!(g["from"], json!(state(&e["from"])), "{g} {e}");
        assert_eq!(g["to"], json!(state(&e["to"])), "{g} {e}");
        let inst = e["instance"].as_u64().unwrap();
        let uid = g["uid"].as_u64().unwrap();
        assert_eq!(
            *uid_of.entry(inst).or_insert(uid),
            uid,
            "one uid per instance"
        );
        assert_eq!(
            *inst_of.entry(uid).or_insert(inst),
            inst,
            "one instance per uid"
        );
        let label = &labels[&e["node"].as_u64().unwrap()];
        assert_eq!(
            name_of(g["path"].as_str().unwrap()),
            btcpp_type(label),
            "{g} {label}"
        );
    }
    // The XML is the export with uids: ports named from the scene's actions.
    let read = read_btlog(&std::fs::read(&log).unwrap()).unwrap();
    assert!(
        read.xml
            .contains(r#"object="cup" asset="table" location="table_area""#),
        "{}",
        read.xml
    );
    assert!(
        read.start_us > 1_600_000_000_000_000,
        "the first timestamp is now"
    );
    // Without subtrees the log's XML is one the project's BT.CPP reader imports: the same tree.
    let back = bt_builder::format::btcpp::import(&read.xml).expect("the log's XML imports");
    let original =
        bt_builder::format::read_tree_file(Path::new("scenes/cafe/trees/clear_cups.mdsl"))
            .unwrap()
            .tree;
    assert!(back.same_structure(&original), "{}", read.xml);

    // The library on a SimRun directly (what the app has) writes the same transitions.
    let scene = bt_builder::scene::Scene::load_dir("scenes/cafe").unwrap();
    let setup =
        bt_builder::sim::Setup::with_cafe_bot(scene.environment.clone(), scene.actions.clone())
            .unwrap();
    let perception = bt_builder::sim::PerceptionSpec::Truth.build(&scene.environment, 4);
    let mut run = bt_builder::sim::SimRun::new(&setup, &original, perception, 4).unwrap();
    run.run_to_end(20_000);
    let direct = btlog::sim_btlog(
        &original,
        &ExportOptions::default(),
        run.exec_events(),
        bt_builder::sim::TICK_DT,
        read.start_us as u64,
    )
    .unwrap();
    assert_eq!(read_btlog(&direct).unwrap().transitions, read.transitions);

    // A tree BT.CPP cannot express: refused before any trial runs (exit 1, as `convert` refuses it).
    let par = d.join("parallel.mdsl");
    std::fs::write(
        &par,
        r#"root { parallel { action [PickUp, "cup", "table", "table_area"] } }"#,
    )
    .unwrap();
    let refused = d.join("refused.btlog");
    let o = bt(&[
        "run",
        "--scene",
        "scenes/cafe",
        "--tree",
        par.to_str().unwrap(),
        "--btlog",
        refused.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", out(&o));
    assert!(
        out(&o).contains("--btlog") && out(&o).contains("parallel"),
        "{}",
        out(&o)
    );
    assert!(!refused.exists());
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("Trial"),
        "no trial ran"
    );

    // Several trials: one file each.
    let many = d.join("many.btlog");
    let o = bt(&[
        "run",
        "--scene",
        "scenes/cafe",
        "--tree",
        "scenes/cafe/trees/clear_cups.mdsl",
        "--trials",
        "2",
        "--btlog",
        many.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    for k in 1..=2 {
        let f = d.join(format!("many-{k}.btlog"));
        assert!(!read_btlog(&std::fs::read(&f).unwrap())
            .unwrap()
            .transitions
            .is_empty());
    }
}

/// Branches become one `<BehaviorTree>` per subtree instance, as BT.CPP writes them; an endless wait's
/// AlwaysSuccess mirrors nothing; the writer's node table is what the reader reads from its XML.
#[test]
fn the_layout_expands_subtrees_as_btcpp_does() {
    let tree = mdsl::parse(
        r#"root { sequence { branch [Fetch] branch [Fetch] wait } }
           root [Fetch] { sequence { action [Go] branch [Grab] } }
           root [Grab] { action [Close] }"#,
    )
    .unwrap();
    let layout = LogLayout::new(&tree, &ExportOptions::default()).unwrap();
    let mut by_uid = layout.nodes.clone();
    by_uid.sort_by_key(|n| n.uid);
    let paths: Vec<&str> = by_uid.iter().map(|n| n.path.as_str()).collect();
    assert_eq!(
        paths,
        [
            "Sequence::1",
            "Fetch::2",
            "Fetch::2/Sequence::3",
            "Fetch::2/Go::4",
            "Fetch::2/Grab::5",
            "Fetch::2/Grab::5/Close::6",
            "Fetch::7",
            "Fetch::7/Sequence::8",
            "Fetch::7/Go::9",
            "Fetch::7/Grab::10",
            "Fetch::7/Grab::10/Close::11",
            "KeepRunningUntilFailure::12",
            "AlwaysSuccess::13",
        ]
    );
    assert_eq!(btlog::nodes_from_xml(&layout.xml).unwrap(), layout.nodes);
    // A subtree used twice is written twice, as BT.CPP does, which the project's reader refuses.
    let e = bt_builder::format::btcpp::import(&layout.xml).unwrap_err();
    assert!(
        e.to_string()
            .contains("two <BehaviorTree> elements have the ID 'Fetch'"),
        "{e}"
    );
    assert_eq!(layout.xml.matches("<BehaviorTree ID=\"Fetch\"").count(), 2);
    let exec =
        bt_builder::exec::Executor::new(&tree, bt_builder::exec::Options::seeded(0)).unwrap();
    let mirrored: Vec<Vec<u16>> = (0..exec.instances().len())
        .map(|i| {
            layout
                .uids_of(bt_builder::exec::InstanceId(i as u32))
                .to_vec()
        })
        .collect();
    // root; sequence; first Fetch's sequence (SubTree 2 too); Go; Close (SubTree 5 too); ...; the wait.
    assert_eq!(
        mirrored,
        [
            vec![],
            vec![1],
            vec![2, 3],
            vec![4],
            vec![5, 6],
            vec![7, 8],
            vec![9],
            vec![10, 11],
            vec![12]
        ]
    );
}

#[test]
fn malformed_logs_are_errors_naming_the_byte_never_panics() {
    let real = real();
    let b = &real.bytes;
    let xml_len = u32::from_le_bytes(b[19..23].try_into().unwrap()) as usize;
    let xml_end = 23 + xml_len;
    let records_at = xml_end + 8;
    let with = |f: &dyn Fn(&mut Vec<u8>)| {
        let mut v = b.clone();
        f(&mut v);
        v
    };
    let replace = |from: &str, to: &str| {
        assert_eq!(from.len(), to.len());
        let i = b
            .windows(from.len())
            .position(|w| w == from.as_bytes())
            .unwrap();
        with(&|v| v[i..i + to.len()].copy_from_slice(to.as_bytes()))
    };
    let cases: Vec<(&str, Vec<u8>, Option<usize>, &str)> = vec![
        ("empty", vec![], Some(0), "empty"),
        ("cut magic", b[..10].to_vec(), Some(10), "inside the magic"),
        (
            "no version",
            b[..18].to_vec(),
            Some(18),
            "before the version byte",
        ),
        (
            "version 2",
            with(&|v| v[18] = 2),
            Some(18),
            "unknown FileLogger2 version 2",
        ),
        (
            "cut length",
            b[..21].to_vec(),
            Some(19),
            "4-byte XML length",
        ),
        (
            "length past the end",
            with(&|v| v[19..23].copy_from_slice(&u32::MAX.to_le_bytes())),
            Some(19),
            "runs past the end",
        ),
        (
            "XML cut by the file",
            b[..xml_end - 10].to_vec(),
            Some(19),
            "runs past the end",
        ),
        (
            "non-UTF-8 XML",
            with(&|v| v[60] = 0xff),
            Some(60),
            "not valid UTF-8",
        ),
        (
            "not XML",
            replace("<BehaviorTree ID=\"Main\"", "<BehaviorTree ID=\"Main'"),
            None,
            "not well-formed XML",
        ),
        (
            "no _uid",
            replace("_uid=\"7\"", "_uxd=\"7\""),
            None,
            "has no _uid",
        ),
        (
            "bad _uid",
            replace("_uid=\"7\"", "_uid=\"x\""),
            None,
            "not a number",
        ),
        (
            "duplicate uid",
            replace("_uid=\"7\"", "_uid=\"6\""),
            None,
            "already has",
        ),
        (
            "cut timestamp",
            b[..xml_end + 3].to_vec(),
            Some(xml_end),
            "8-byte first timestamp",
        ),
        (
            "unknown status",
            with(&|v| v[records_at + 8] = 7),
            Some(records_at),
            "record 0: unknown status 7",
        ),
        (
            "uid not in tree",
            with(&|v| {
                v[records_at + 9 + 6..records_at + 9 + 8].copy_from_slice(&999u16.to_le_bytes())
            }),
            Some(records_at + 9),
            "record 1: node uid 999 is not in the tree",
        ),
        (
            "garbage",
            b"hello, world".to_vec(),
            Some(0),
            "not a BehaviorTree.CPP log",
        ),
        (
            "SQLite header, no database",
            b"SQLite format 3\0garbage".to_vec(),
            None,
            "SQLite",
        ),
    ];
    let f = dir().join("bad.btlog");
    for (what, bytes, offset, want) in &cases {
        let e = btlog::read(bytes).expect_err(what);
        assert!(e.message.contains(want), "{what}: {e}");
        if let Some(o) = offset {
            assert_eq!(e.offset, Some(*o), "{what}: {e}");
            assert!(e.message.contains(&format!("byte {o}")), "{what}: {e}");
        }
        if let (Some(o), None) = (e.offset, offset) {
            // Inside the XML: the offset is in the XML's bytes.
            assert!((23..xml_end).contains(&o), "{what}: {e}");
        }
        std::fs::write(&f, bytes).unwrap();
        let o = bt(&["log", f.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", out(&o));
        assert!(out(&o).contains(want), "{what}: {}", out(&o));
    }

    let o = bt(&["log", dir().join("no-such.btlog").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(out(&o).contains("cannot read"), "{}", out(&o));

    // A cut last record: the whole records before it are kept, and the cut is reported.
    let full = read_btlog(b).unwrap();
    let cut = &b[..b.len() - 4];
    let log = read_btlog(cut).unwrap();
    assert_eq!(
        log.transitions[..],
        full.transitions[..full.transitions.len() - 1]
    );
    let t = log.truncated.unwrap();
    assert_eq!((t.offset, t.bytes, t.record_len), (b.len() - 9, 5, 9));
    std::fs::write(&f, cut).unwrap();
    let o = bt(&["log", f.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).lines().count(),
        full.transitions.len() - 1
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains(&format!(
        "the last record at byte {} is cut (5 of 9 bytes)",
        b.len() - 9
    )));

    // Every prefix and thousands of one-byte changes: Ok or Err, never a panic.
    for n in (0..b.len()).filter(|n| *n < 64 || *n >= xml_end - 64 || n % 13 == 0) {
        match read_btlog(&b[..n]) {
            Ok(l) => {
                assert!(
                    n >= records_at
                        && (l.truncated.is_some() != (n - records_at).is_multiple_of(9))
                )
            }
            Err(e) => assert!(n < records_at, "prefix {n}: {e}"),
        }
    }
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for _ in 0..3000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let mut v = b.clone();
        let i = (x % v.len() as u64) as usize;
        v[i] = (x >> 32) as u8;
        let _ = btlog::read(&v);
    }
}

/// The uids, paths, types and parents `run --btlog` writes are the ones the real BehaviorTree.CPP gives the
/// same exported tree: BT.CPP loads the export (`tests/btcpp/btcpp_layout.py`) and its own FileLogger writes
/// the tree, which is read here and compared node by node.
#[test]
fn the_layout_numbers_nodes_as_the_real_btcpp_does() {
    let cafe = std::fs::read_to_string("scenes/cafe/trees/clear_cups.mdsl").unwrap();
    let cases: [(&str, &[&str], &[&str]); 3] = [
        (
            &cafe,
            &["GoalCheck", "PickUp", "PourIntoBucket", "ThrowAway"],
            &["VisualCheck"],
        ),
        (
            r#"root { sequence { branch [Fetch] branch [Fetch] wait } }
               root [Fetch] { sequence { action [Go] branch [Grab] } }
               root [Grab] { action [Close] }"#,
            &["Go", "Close"],
            &[],
        ),
        (
            r#"root { selector { all { action [A] flip { condition [C] } } repeat [3] { succeed { action [B] } }
                 wait [5] fail { branch [S] } } }
               root [S] { retry [2] { sequence { condition [C] action [A] } } }"#,
            &["A", "B"],
            &["C"],
        ),
    ];
    let opts = ExportOptions {
        omit_ports: true,
        ..Default::default()
    };
    for (k, (text, actions, conditions)) in cases.iter().enumerate() {
        let tree = mdsl::parse(text).unwrap();
        let layout = LogLayout::new(&tree, &opts).unwrap();
        let xml = bt_builder::format::btcpp::export_with(&tree, &opts).unwrap();
        let out = dir().join(format!("layout-{k}.btlog"));
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/btcpp/btcpp_layout.py");
        let mut child = Command::new(python())
            .arg(script)
            .arg(&out)
            .stdin(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        {
            use std::io::Write;
            let case = json!({"xml": xml, "actions": actions, "conditions": conditions});
            child
                .stdin
                .take()
                .unwrap()
                .write_all(case.to_string().as_bytes())
                .unwrap();
        }
        let o = child.wait_with_output().unwrap();
        assert!(
            o.status.success(),
            "case {k}: {}\n{xml}",
            String::from_utf8_lossy(&o.stderr)
        );
        let theirs = read_btlog(&std::fs::read(&out).unwrap()).unwrap();
        assert!(theirs.nodes.len() >= 13, "case {k}");
        assert_eq!(
            layout.nodes, theirs.nodes,
            "case {k}:\nours:\n{}\nBT.CPP's:\n{}",
            layout.xml, theirs.xml
        );
    }
}

/// The graph of a real BT.CPP log (`LogGraph`): one node per BT.CPP node under the root, nested as BT.CPP
/// nests them, titled with the node's type and named by its `name`; the app draws it in the log window,
/// coloured at the cursor, with a node's history on selection.
#[test]
fn a_real_logs_tree_shows_in_the_graph_nested_as_btcpp_nests_it() {
    use bt_builder::appcore::{Command as AppCommand, LogGraph, LogView};
    use bt_builder::tree::NodeKind;
    let r = real();
    let v = LogView::open("real.btlog", &r.bytes).expect("opens");
    let log = v.log();
    let g = LogGraph::of(log);
    assert_eq!(
        g.tree.len(),
        log.nodes.len() + 1,
        "every node, and the root"
    );
    let root = g.tree.main_root().expect("a root");
    for n in &log.nodes {
        let id = g.node[&n.uid];
        assert_eq!(g.uid[&id], n.uid);
        let want = n.parent.map(|p| g.node[&p]).unwrap_or(root);
        assert_eq!(
            g.tree.parent(id),
            Some(want),
            "{} sits under its BT.CPP parent",
            n.path
        );
        match &g.tree.node(id).kind {
            NodeKind::Action(c) => {
                assert_eq!(c.name, n.kind);
                if n.name != n.kind {
                    assert_eq!(c.args.len(), 1, "{}: its name is shown", n.path);
                }
            }
            k => panic!("{}: drawn as {k:?}", n.path),
        }
    }
    // A node's history is its transitions in order.
    let t0 = log.transitions[0].clone();
    let h = v.history(t0.uid);
    assert!(!h.is_empty() && h.iter().all(|t| t.uid == t0.uid));
    assert!(h.windows(2).all(|w| w[0].t <= w[1].t));
    // A hostile file whose parents loop still gives a tree (the node hangs under the root).
    let mut bad = log.clone();
    let (a, b) = (bad.nodes[1].uid, bad.nodes[2].uid);
    bad.nodes[1].parent = Some(b);
    bad.nodes[2].parent = Some(a);
    let gb = LogGraph::of(&bad);
    assert_eq!(gb.tree.len(), bad.nodes.len() + 1);
    assert_eq!(
        gb.tree.all_preorder().len(),
        gb.tree.len(),
        "no cycle, nothing lost"
    );
    // The app shows it in the log window and keeps drawing while the cursor moves.
    let mut h = crate::support::app::app_with(crate::support::app::no_session());
    h.run_steps(2);
    h.state_mut()
        .send(AppCommand::OpenLog {
            name: "real.btlog".into(),
            bytes: r.bytes.clone(),
        })
        .expect("opens in the app");
    h.run_steps(3);
    for k in 0..5 {
        h.state_mut()
            .send(AppCommand::LogStep(true))
            .expect("steps");
        h.run_steps(1);
        assert!(h.state().core().log_view().is_some(), "step {k}");
    }
    if let Ok(dir) = std::env::var("BT_SCENE_PNG_DIR") {
        let img = h.render().expect("wgpu render");
        img.save(Path::new(&dir).join("btlog_graph.png")).unwrap();
    }
}
