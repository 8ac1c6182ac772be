//! The Groot2 protocol (`app/groot2`): the monitor against a real BehaviorTree.CPP publisher (PyPI
//! `behaviortreepy` 0.1.4), compared with BT.CPP's own FileLogger; the project's server against the
//! project's monitor, against a Python client written from the protocol header (PyPI `pyzmq`), and behind
//! `bt-builder run --serve-groot2`; and malformed replies decoded to errors.
//!
//! Fails (does not skip) when Python, behaviortreepy or pyzmq is missing: tests/run.sh installs them.

use bt_builder::exec::{Executor, Options};
use bt_builder::format::{btcpp, mdsl};
use bt_builder::groot2::protocol::{
    self, decode_blackboards, decode_breakpoint_reached, decode_hooks, decode_recording_start,
    decode_reply, decode_request, decode_status, decode_transitions, NodeState, ProtocolError,
    RequestHeader, RequestType,
};
use bt_builder::groot2::tree::{importable_xml, parse_served_tree};
use bt_builder::groot2::{
    msgpack, ConnectionState, Groot2Server, Monitor, MonitorOptions, NodeStatus,
    ObservedTransition, ServedRun, Transition,
};
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

use crate::support::net::free_port_pair;

fn python() -> String {
    std::env::var("PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Lines of a child's stream, read on a thread.
fn lines_of(r: impl Read + Send + 'static) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(r).lines() {
            match line {
                Ok(l) => {
                    if tx.send(l).is_err() {
                        break;
                    }
                }
                Err(_) => break,
            }
        }
    });
    rx
}

/// Waits for a line containing `what`; returns every line read so far.
fn wait_for(rx: &mpsc::Receiver<String>, what: &str, timeout: Duration, who: &str) -> Vec<String> {
    let end = Instant::now() + timeout;
    let mut seen = Vec::new();
    loop {
        let left = end.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(l) => {
                let hit = l.contains(what);
                seen.push(l);
                if hit {
                    return seen;
                }
            }
            Err(_) => panic!("{who} never said {what:?}; it said:\n{}", seen.join("\n")),
        }
    }
}

/// Kills a child on drop (a failed assertion must not leave a publisher running).
struct Reap(Child);

impl Drop for Reap {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start_publisher(
    port: u16,
    log: &Path,
    ticks: u32,
    extra: &[&str],
) -> (Reap, mpsc::Receiver<String>) {
    let mut child = Command::new(python())
        .arg(root().join("tests/groot2/publish.py"))
        .arg(port.to_string())
        .arg(log)
        .arg(ticks.to_string())
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {} ({e}); install Python 3 and `python3 -m pip install behaviortreepy==0.1.4`", python()));
    let out = lines_of(child.stdout.take().unwrap());
    let said = wait_for(&out, "ready", Duration::from_secs(30), "publish.py");
    assert_eq!(
        said.last().map(String::as_str),
        Some("ready"),
        "publish.py could not start (behaviortreepy==0.1.4 with Groot2 is needed): {said:?}"
    );
    (Reap(child), out)
}

// ---------------------------------------------------------------------------------------------------------
// A small reader of BT.CPP's FileLogger2 files, independent of the project's code.

struct BtLog {
    xml: String,
    records: Vec<(u64, u16, u8)>,
}

fn read_btlog(bytes: &[u8]) -> BtLog {
    let magic = b"BTCPP4-FileLogger2";
    assert!(bytes.starts_with(magic), "not a FileLogger2 file");
    let mut at = magic.len();
    assert_eq!(bytes[at], 1, "FileLogger2 version");
    at += 1;
    let len = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    at += 4;
    let xml = String::from_utf8(bytes[at..at + len].to_vec()).unwrap();
    at += len;
    at += 8; // the first timestamp
    let rest = &bytes[at..];
    assert_eq!(rest.len() % 9, 0, "records are 9 bytes each");
    let records = rest
        .chunks_exact(9)
        .map(|c| {
            let mut t = [0u8; 8];
            t[..6].copy_from_slice(&c[..6]);
            (
                u64::from_le_bytes(t),
                u16::from_le_bytes([c[6], c[7]]),
                c[8],
            )
        })
        .collect();
    BtLog { xml, records }
}

fn status_name(b: u8) -> &'static str {
    ["IDLE", "RUNNING", "SUCCESS", "FAILURE", "SKIPPED"][b as usize]
}

// ---------------------------------------------------------------------------------------------------------
// (a) bt-builder monitor against BT.CPP's Groot2Publisher, compared with BT.CPP's FileLogger.

#[test]
fn monitor_sees_exactly_the_transitions_btcpp_logs() {
    let dir = std::env::temp_dir().join(format!("bt-groot2-a-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("run.btlog");
    let port = free_port_pair();
    let (mut publisher, py_out) = start_publisher(port, &log, 120, &["--wait"]);
    let mut monitor = Command::new(env!("CARGO_BIN_EXE_bt-builder"))
        .args([
            "monitor",
            &format!("127.0.0.1:{port}"),
            "--json",
            "--duration",
            "9",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mon_err = lines_of(monitor.stderr.take().unwrap());
    let mut mon_out = monitor.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        mon_out.read_to_string(&mut s).unwrap();
        s
    });
    wait_for(
        &mon_err,
        "recording transitions (42 nodes)",
        Duration::from_secs(15),
        "bt-builder monitor",
    );
    // Only now does BT.CPP start ticking: every transition happens while the monitor records.
    let stdin = publisher.0.stdin.as_mut().unwrap();
    stdin.write_all(b"go\n").unwrap();
    stdin.flush().unwrap();
    wait_for(&py_out, "done", Duration::from_secs(30), "publish.py");
    let status = monitor.wait().unwrap();
    let out = reader.join().unwrap();
    assert_eq!(
        status.code(),
        Some(0),
        "monitor exit status; output:\n{out}"
    );
    assert!(publisher.0.wait().unwrap().success());

    let btlog = read_btlog(&std::fs::read(&log).unwrap());
    assert!(
        btlog.records.len() > 1000,
        "BT.CPP logged only {} transitions",
        btlog.records.len()
    );
    eprintln!(
        "BT.CPP's FileLogger wrote {} transitions",
        btlog.records.len()
    );
    let lines: Vec<&str> = out.lines().collect();
    // The exact shape of a line.
    let first = lines.first().expect("the monitor printed transitions");
    assert!(
        first.starts_with("{\"t\": ")
            && first.contains(", \"uid\": ")
            && first.contains(", \"path\": \"")
            && first.contains(", \"from\": \"")
            && first.ends_with("\"}"),
        "{first}"
    );
    let seen: Vec<Value> = lines
        .iter()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    assert_eq!(
        seen.len(),
        btlog.records.len(),
        "the monitor saw {} transitions, BT.CPP's FileLogger wrote {}",
        seen.len(),
        btlog.records.len()
    );
    // Names by uid, from the XML the FileLogger wrote.
    let doc = roxmltree::Document::parse(&btlog.xml).unwrap();
    let names: HashMap<u16, (String, String)> = doc
        .descendants()
        .filter_map(|n| {
            let uid = n.attribute("_uid")?.parse().ok()?;
            Some((
                uid,
                (
                    n.tag_name().name().to_string(),
                    n.attribute("name").unwrap_or("").to_string(),
                ),
            ))
        })
        .collect();
    assert_eq!(names.len(), 42);
    let mut prev: HashMap<u16, u8> = HashMap::new();
    let mut offsets = Vec::new();
    for (i, (s, &(t_us, uid, status))) in seen.iter().zip(&btlog.records).enumerate() {
        assert_eq!(s["uid"], uid, "transition {i}: {s}");
        assert_eq!(s["to"], status_name(status), "transition {i}: {s}");
        let from = prev.insert(uid, status).unwrap_or(0);
        assert_eq!(s["from"], status_name(from), "transition {i}: {s}");
        let path = s["path"].as_str().unwrap();
        let (tag, name) = &names[&uid];
        if tag != "SubTree" {
            assert!(
                path == name || path.ends_with(&format!("/{name}")),
                "transition {i}: path {path} for {name}"
            );
        }
        let t = s["t"].as_f64().unwrap();
        offsets.push((t * 1e6).round() as i64 - t_us as i64);
    }
    // Both loggers get the same timestamp per change: the times differ by one constant (the two start
    // times), to the microsecond.
    let (lo, hi) = (
        *offsets.iter().min().unwrap(),
        *offsets.iter().max().unwrap(),
    );
    assert!(hi - lo <= 2, "time offsets vary from {lo} to {hi} µs");
    let path_of = |name: &str| {
        seen.iter()
            .find(|s| s["path"].as_str().unwrap().ends_with(name))
            .map(|s| s["path"].as_str().unwrap().to_string())
    };
    assert_eq!(path_of("/group0").as_deref(), Some("main/try0/group0"));
    assert_eq!(
        path_of("/near").as_deref(),
        Some("main/pick_left/fs/pick/approach/near")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn wait_until(timeout: Duration, what: &str, mut f: impl FnMut() -> bool) {
    let end = Instant::now() + timeout;
    while !f() {
        assert!(Instant::now() < end, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn fast() -> MonitorOptions {
    MonitorOptions {
        poll_interval: Duration::from_millis(10),
        reconnect_delay: Duration::from_millis(100),
        blackboard_interval: Some(Duration::from_millis(100)),
        ..Default::default()
    }
}

#[test]
fn monitor_reads_btcpp_blackboards_and_stops_at_a_breakpoint() {
    let dir = std::env::temp_dir().join(format!("bt-groot2-bp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let port = free_port_pair();
    let (mut publisher, _out) = start_publisher(port, &dir.join("bp.btlog"), 0, &["--forever"]);
    let monitor = Monitor::start(&format!("127.0.0.1:{port}"), fast()).unwrap();
    wait_until(Duration::from_secs(10), "a connection", || {
        matches!(
            monitor.state(),
            ConnectionState::Connected { recording: true }
        )
    });
    let tree = monitor.tree().unwrap();
    assert_eq!(tree.served.nodes.len(), 42);
    // The project's import reads BT.CPP's served tree (its nodes all have MDSL counterparts).
    let project = tree.project.as_ref().expect("the served tree imports");
    assert!(mdsl::print(project).contains("retry [2]"));
    wait_until(Duration::from_secs(5), "the root blackboard", || {
        monitor.blackboards().contains_key("MainTree")
    });
    let bb = &monitor.blackboards()["MainTree"];
    assert_eq!(bb.get("target"), Some(&Value::from("cup")), "{bb:?}");
    assert_eq!(bb.get("count"), Some(&Value::from(3)), "{bb:?}");
    assert_eq!(bb.get("speed"), Some(&Value::from(0.5)), "{bb:?}");
    // BT.CPP 4.8 exports a bool entry set from Python as the number 1.
    assert_eq!(bb.get("holding"), Some(&Value::from(1)), "{bb:?}");

    let w2 = *tree
        .served
        .nodes
        .values()
        .find(|n| n.name == "w2")
        .map(|n| &n.uid)
        .unwrap();
    monitor.set_breakpoint(w2);
    wait_until(Duration::from_secs(5), "the breakpoint", || {
        monitor.breakpoints_reached().contains(&w2)
    });
    assert_eq!(monitor.hooks_supported(), Some(true));
    assert_eq!(monitor.hooks().len(), 1, "{:?}", monitor.hooks());
    // The tree waits at the breakpoint: nothing changes any more.
    std::thread::sleep(Duration::from_millis(100));
    monitor.take_transitions();
    std::thread::sleep(Duration::from_millis(400));
    assert_eq!(monitor.take_transitions(), Vec::new());
    // Removing the breakpoint wakes the node (it is ticked as usual), and the tree goes on.
    monitor.remove_breakpoint(w2);
    wait_until(Duration::from_secs(5), "the tree going on", || {
        !monitor.take_transitions().is_empty()
    });
    drop(publisher.0.stdin.take());
    assert!(publisher.0.wait().unwrap().success());
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------------------
// (b) The project's server.

const TREE: &str = r#"root {
    sequence {
        action [PickUp, "cup"]
        branch [Check]
        selector {
            condition [IsFull, "cup"]
            action [PourOut, "cup"]
        }
        branch [Check]
        wait
    }
}
root [Check] {
    sequence {
        condition [Sees, "cup"]
        flip { action [Drop] }
    }
}"#;

fn served_run(text: &str) -> (bt_builder::tree::Tree, ServedRun) {
    let tree = mdsl::parse(text).unwrap();
    let exec = Executor::new(&tree, Options::seeded(1)).unwrap();
    let run = ServedRun::new(&tree, &exec, &btcpp::ExportOptions::default()).unwrap();
    (tree, run)
}

/// A fixed sequence of status changes over the uids (each differs from the node's status before).
fn script(uids: &[u16], n: usize) -> Vec<(u16, NodeStatus)> {
    let order = [
        NodeStatus::Running,
        NodeStatus::Success,
        NodeStatus::Idle,
        NodeStatus::Running,
        NodeStatus::Failure,
        NodeStatus::Idle,
    ];
    let mut step: HashMap<u16, usize> = HashMap::new();
    (0..n)
        .map(|i| {
            let uid = uids[(i * 7) % uids.len()];
            let k = step.entry(uid).or_insert(0);
            let s = order[*k % order.len()];
            *k += 1;
            (uid, s)
        })
        .collect()
}

#[test]
fn served_run_numbers_nodes_like_btcpp_and_maps_every_instance() {
    let (tree, run) = served_run(TREE);
    let served = parse_served_tree(&run.xml).unwrap();
    // Main: Sequence, PickUp, SubTree, [Check: Sequence, Sees, Inverter, Drop], Fallback, IsFull, PourOut,
    // SubTree, [Check ...], KeepRunningUntilFailure, AlwaysSuccess.
    assert_eq!(served.nodes.len(), 17);
    let tags: Vec<&str> = served.nodes.values().map(|n| n.tag.as_str()).collect();
    assert_eq!(
        tags,
        [
            "Sequence",
            "PickUp",
            "SubTree",
            "Sequence",
            "Sees",
            "Inverter",
            "Drop",
            "Fallback",
            "IsFull",
            "PourOut",
            "SubTree",
            "Sequence",
            "Sees",
            "Inverter",
            "Drop",
            "KeepRunningUntilFailure",
            "AlwaysSuccess"
        ]
    );
    assert_eq!(served.nodes[&3].full_path, "Check::3");
    assert_eq!(served.nodes[&5].full_path, "Check::3/Sees::5");
    assert_eq!(
        served.nodes[&5].path,
        "Sequence::1/Check::3/Sequence::4/Sees::5"
    );
    assert_eq!(served.nodes[&4].parent, Some(3));
    assert!(run
        .xml
        .contains("<BehaviorTree ID=\"Check\" _fullpath=\"Check::11\">"));
    // Every executor instance but the main root (BT.CPP's <BehaviorTree> is no node) is shown by a uid, the
    // SubTree and its root by the same instance.
    assert!(run.uids[0].is_empty());
    assert!(
        run.uids[1..].iter().all(|u| !u.is_empty()),
        "{:?}",
        run.uids
    );
    let all: usize = run.uids.iter().map(Vec::len).sum();
    assert_eq!(all, 17);
    assert!(run.uids.iter().any(|u| u == &vec![3, 4]));
    assert!(run.uids.iter().any(|u| u == &vec![16, 17]));
    // What a monitor imports is the tree served.
    let back = btcpp::import(&importable_xml(&run.xml).unwrap()).unwrap();
    assert!(back.same_structure(&tree), "{}", mdsl::print(&back));
}

#[test]
fn project_server_with_the_project_monitor() {
    let (tree, run) = served_run(TREE);
    let port = free_port_pair();
    let server = Groot2Server::start(&port.to_string(), &run.xml).unwrap();
    let mut monitor = Monitor::start(&format!("127.0.0.1:{port}"), fast()).unwrap();
    wait_until(Duration::from_secs(10), "a connection", || {
        matches!(
            monitor.state(),
            ConnectionState::Connected { recording: true }
        )
    });
    let watched = monitor.tree().unwrap();
    assert_eq!(watched.served.xml, run.xml);
    assert_eq!(watched.session, 1);
    assert!(watched.project.as_ref().unwrap().same_structure(&tree));

    let uids: Vec<u16> = (1..=17).collect();
    let changes = script(&uids, 600);
    for chunk in changes.chunks(25) {
        server.update(chunk);
        std::thread::sleep(Duration::from_millis(3));
    }
    let mut got: Vec<ObservedTransition> = Vec::new();
    wait_until(Duration::from_secs(10), "every transition", || {
        got.extend(monitor.take_transitions());
        got.len() >= changes.len()
    });
    assert_eq!(got.len(), changes.len());
    let mut current: HashMap<u16, NodeStatus> = HashMap::new();
    for (g, &(uid, to)) in got.iter().zip(&changes) {
        assert_eq!((g.uid, g.to), (uid, to));
        assert_eq!(g.from, current.insert(uid, to).unwrap_or(NodeStatus::Idle));
        assert_eq!(g.path, watched.served.nodes[&uid].path);
    }
    assert!(got.windows(2).all(|w| w[0].time_us <= w[1].time_us));
    let statuses = monitor.statuses();
    for (uid, s) in &current {
        assert_eq!(statuses[uid], *s);
    }

    // Blackboards.
    let mut table = BTreeMap::new();
    table.insert("object".to_string(), Value::from("cup"));
    table.insert("attempts".to_string(), Value::from(2));
    server.set_blackboard("Main", table.clone());
    wait_until(Duration::from_secs(5), "the blackboard", || {
        monitor.blackboards().get("Main") == Some(&table)
    });

    // Breakpoints are refused, with a reason.
    monitor.take_errors();
    monitor.set_breakpoint(2);
    let mut errors = Vec::new();
    wait_until(Duration::from_secs(5), "the refusal", || {
        errors.extend(monitor.take_errors());
        monitor.hooks_supported() == Some(false)
    });
    errors.extend(monitor.take_errors());
    assert!(
        errors
            .iter()
            .any(|e| e.contains("breakpoints are not supported")),
        "{errors:?}"
    );

    // A new tree (a new tree id): the monitor reads it again by itself.
    let (_, other) = served_run("root { sequence { action [A] action [B] } }");
    server.set_tree(&other.xml).unwrap();
    wait_until(Duration::from_secs(10), "the new tree", || {
        monitor.tree().is_some_and(|t| t.session == 2)
            && matches!(monitor.state(), ConnectionState::Connected { .. })
    });
    assert_eq!(monitor.tree().unwrap().served.nodes.len(), 3);

    // The process restarts: the same port, a new server.
    server.stop();
    wait_until(Duration::from_secs(10), "the lost connection", || {
        matches!(monitor.state(), ConnectionState::Connecting { .. })
    });
    let server = Groot2Server::start(&port.to_string(), &run.xml).unwrap();
    wait_until(Duration::from_secs(15), "the reconnection", || {
        monitor.tree().is_some_and(|t| t.session == 3)
            && matches!(monitor.state(), ConnectionState::Connected { .. })
    });
    server.update(&[(1, NodeStatus::Running)]);
    let mut got = Vec::new();
    wait_until(
        Duration::from_secs(5),
        "a transition after the restart",
        || {
            got.extend(monitor.take_transitions());
            !got.is_empty()
        },
    );
    assert_eq!(
        (got[0].session, got[0].uid, got[0].to),
        (3, 1, NodeStatus::Running)
    );
    monitor.stop();
    server.stop();
}

#[test]
fn project_server_with_a_python_client_written_from_the_protocol_header() {
    let text = std::fs::read_to_string(root().join("scenes/cafe/trees/clear_cups.mdsl")).unwrap();
    let (_, run) = served_run(&text);
    let port = free_port_pair();
    let server = Groot2Server::start(&format!("127.0.0.1:{port}"), &run.xml).unwrap();
    let mut table = BTreeMap::new();
    table.insert("cup".to_string(), Value::from("full"));
    server.set_blackboard("Main", table);
    let mut client = Command::new(python())
        .arg(root().join("tests/groot2/client.py"))
        .arg(port.to_string())
        .arg("1.0")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    let err = lines_of(client.stderr.take().unwrap());
    assert!(
        server.wait_for_recording(Duration::from_secs(15)),
        "the Python client never started recording (is pyzmq installed? python3 -m pip install pyzmq): {:?}",
        err.try_iter().collect::<Vec<_>>()
    );
    let n = served_tree_len(&run.xml);
    let uids: Vec<u16> = (1..=n as u16).collect();
    let changes = script(&uids, 300);
    for chunk in changes.chunks(20) {
        server.update(chunk);
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut out = String::new();
    client
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    let status = client.wait().unwrap();
    assert!(
        status.success(),
        "client.py: {status}: {:?}",
        err.try_iter().collect::<Vec<_>>()
    );
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["xml"], run.xml.as_str());
    assert_eq!(v["tree_id"], hex(&server.tree_id()));
    let before = v["status_before"].as_array().unwrap();
    assert_eq!(before.len(), n);
    assert!(before.iter().all(|s| s[1] == 0), "{before:?}");
    let ts = v["transitions"].as_array().unwrap();
    let pairs: Vec<(u16, u8)> = ts
        .iter()
        .map(|t| (t[1].as_u64().unwrap() as u16, t[2].as_u64().unwrap() as u8))
        .collect();
    let expected: Vec<(u16, u8)> = changes.iter().map(|&(u, s)| (u, s.byte())).collect();
    assert_eq!(pairs, expected);
    let times: Vec<u64> = ts.iter().map(|t| t[0].as_u64().unwrap()).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    assert!(*times.last().unwrap() < 5_000_000, "{times:?}");
    // The statuses after: the last change of each node, 10 + the status before for a node back to idle.
    let mut last: HashMap<u16, (NodeStatus, NodeStatus)> = HashMap::new();
    for &(u, s) in &changes {
        let before = last.get(&u).map(|x| x.1).unwrap_or(NodeStatus::Idle);
        last.insert(u, (before, s));
    }
    for s in v["status_after"].as_array().unwrap() {
        let uid = s[0].as_u64().unwrap() as u16;
        let want = match last.get(&uid) {
            Some(&(before, NodeStatus::Idle)) => 10 + before.byte(),
            Some(&(_, now)) => now.byte(),
            None => 0,
        };
        assert_eq!(s[1], want, "node {uid}");
    }
    // MessagePack {"Main": {"cup": "full"}}.
    assert_eq!(v["blackboard"], "81a44d61696e81a3637570a466756c6c");
    assert_eq!(v["hooks"], "[]");
    assert_eq!(
        v["bad_header"],
        serde_json::json!(["error", "wrong request header"])
    );
    assert_eq!(
        v["unknown_type"],
        serde_json::json!(["error", "Request not recognized"])
    );
    assert_eq!(
        v["no_payload"],
        serde_json::json!(["error", "must be 2 parts message"])
    );
    server.stop();
}

fn served_tree_len(xml: &str) -> usize {
    parse_served_tree(xml).unwrap().nodes.len()
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

#[test]
fn run_serves_its_executor_over_groot2() {
    let dir = std::env::temp_dir().join(format!("bt-groot2-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("run.jsonl");
    let port = free_port_pair();
    let tree_file = "scenes/cafe/trees/clear_cups.mdsl";
    let child = Command::new(env!("CARGO_BIN_EXE_bt-builder"))
        .current_dir(root())
        .args([
            "run",
            "--scene",
            "scenes/cafe",
            "--tree",
            tree_file,
            "--serve-groot2",
            &port.to_string(),
            "--serve-wait",
            "30",
            "--serve-linger",
            "1.5",
            "--trace",
        ])
        .arg(&trace)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut child = Reap(child);
    let err = lines_of(child.0.stderr.take().unwrap());
    wait_for(
        &err,
        "groot2: serving the run at",
        Duration::from_secs(60),
        "bt-builder run",
    );
    let monitor = Monitor::start(&format!("127.0.0.1:{port}"), fast()).unwrap();
    let status = child.0.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(0),
        "{:?}",
        err.try_iter().collect::<Vec<_>>()
    );
    let got = monitor.take_transitions();
    let watched = monitor.tree().unwrap();

    // What the run did, from its trace, shown through the same uids.
    let text = std::fs::read_to_string(root().join(tree_file)).unwrap();
    let (_, run) = served_run(&text);
    let mut current: HashMap<u16, NodeStatus> = HashMap::new();
    let mut expected = Vec::new();
    for line in std::fs::read_to_string(&trace).unwrap().lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        if v["type"] != "event" {
            continue;
        }
        let inst = v["instance"].as_u64().unwrap() as usize;
        let to = match v["to"].as_str().unwrap() {
            "ready" => NodeStatus::Idle,
            "running" => NodeStatus::Running,
            "succeeded" => NodeStatus::Success,
            "failed" => NodeStatus::Failure,
            other => panic!("state {other}"),
        };
        for &uid in &run.uids[inst] {
            let from = current.insert(uid, to).unwrap_or(NodeStatus::Idle);
            if from != to {
                expected.push((uid, from, to));
            }
        }
    }
    assert!(expected.len() > 30, "{}", expected.len());
    let seen: Vec<(u16, NodeStatus, NodeStatus)> =
        got.iter().map(|t| (t.uid, t.from, t.to)).collect();
    assert_eq!(seen, expected);
    // The root succeeded, as the run reported.
    assert_eq!(
        monitor.statuses()[&watched.served.root.unwrap()],
        NodeStatus::Success
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------------------
// (c) Malformed replies are errors, never panics.

fn header(kind: RequestType, id: u32) -> RequestHeader {
    RequestHeader { kind, id }
}

fn reply_header(kind: u8, id: u32, protocol: u8) -> Vec<u8> {
    let mut h = vec![protocol, kind];
    h.extend_from_slice(&id.to_le_bytes());
    h.extend_from_slice(&[7u8; 16]);
    h
}

#[test]
fn malformed_replies_are_errors() {
    let st = header(RequestType::Status, 5);
    let good = reply_header(b'S', 5, 2);
    type Case = (&'static str, Vec<Vec<u8>>, RequestHeader, &'static str);
    let cases: Vec<Case> = vec![
        ("no frames", vec![], st, "empty message"),
        ("empty header", vec![vec![]], st, "reply header is 0 bytes"),
        (
            "truncated header",
            vec![good[..21].to_vec(), vec![]],
            st,
            "is 21 bytes long, expected 22",
        ),
        (
            "request-sized header",
            vec![good[..6].to_vec(), vec![]],
            st,
            "is 6 bytes long",
        ),
        (
            "long header",
            vec![[good.clone(), vec![0]].concat(), vec![]],
            st,
            "is 23 bytes long",
        ),
        (
            "protocol 1",
            vec![reply_header(b'S', 5, 1), vec![]],
            st,
            "protocol byte is 1, expected 2",
        ),
        (
            "protocol 3",
            vec![reply_header(b'S', 5, 3), vec![]],
            st,
            "protocol byte is 3",
        ),
        (
            "other type",
            vec![reply_header(b'T', 5, 2), vec![]],
            st,
            "does not answer the request",
        ),
        (
            "other id",
            vec![reply_header(b'S', 6, 2), vec![]],
            st,
            "does not answer the request",
        ),
        (
            "no payload",
            vec![good.clone()],
            st,
            "without its payload frame",
        ),
        (
            "three frames",
            vec![good.clone(), vec![], vec![]],
            st,
            "with 3 frames",
        ),
        (
            "error reply",
            vec![b"error".to_vec(), b"Node ID not found".to_vec()],
            st,
            "Node ID not found",
        ),
        ("bare error", vec![b"error".to_vec()], st, "no reason given"),
        (
            "payload to a hook insert",
            vec![reply_header(b'I', 5, 2), b"x".to_vec()],
            header(RequestType::HookInsert, 5),
            "with 2 frames",
        ),
    ];
    for (name, frames, request, want) in cases {
        let refs: Vec<&[u8]> = frames.iter().map(Vec::as_slice).collect();
        match decode_reply(&refs, &request) {
            Ok(r) => panic!("{name}: decoded {r:?}"),
            Err(e) => assert!(e.to_string().contains(want), "{name}: {e}"),
        }
    }

    // Payloads.
    type PayloadCase = (&'static str, Result<(), ProtocolError>, &'static str);
    let bb_err = |b: &[u8]| decode_blackboards(b).map(|_| ());
    let payloads: Vec<PayloadCase> = vec![
        (
            "status of 2 bytes",
            decode_status(&[1, 0]).map(|_| ()),
            "2 bytes is not a whole number of 3-byte",
        ),
        (
            "status of 4 bytes",
            decode_status(&[1, 0, 0, 2]).map(|_| ()),
            "3-byte records",
        ),
        (
            "status 5",
            decode_status(&[1, 0, 5]).map(|_| ()),
            "node 1 has unknown status value 5",
        ),
        (
            "status 10",
            decode_status(&[2, 0, 10]).map(|_| ()),
            "node 2 has unknown status value 10",
        ),
        (
            "status 15",
            decode_status(&[2, 0, 15]).map(|_| ()),
            "unknown status value 15",
        ),
        (
            "status 255",
            decode_status(&[0, 1, 255]).map(|_| ()),
            "node 256 has unknown status value 255",
        ),
        (
            "transitions of 8 bytes",
            decode_transitions(&[0; 8]).map(|_| ()),
            "9-byte records",
        ),
        (
            "transitions of 10 bytes",
            decode_transitions(&[0; 10]).map(|_| ()),
            "10 bytes",
        ),
        (
            "transition status 7",
            decode_transitions(&[0, 0, 0, 0, 0, 0, 3, 0, 7]).map(|_| ()),
            "node 3 has unknown status value 7",
        ),
        (
            "transition status 11",
            decode_transitions(&[0, 0, 0, 0, 0, 0, 3, 0, 11]).map(|_| ()),
            "unknown status value 11",
        ),
        (
            "empty start time",
            decode_recording_start(b"").map(|_| ()),
            "expected the start time",
        ),
        (
            "start time with a sign",
            decode_recording_start(b"-5").map(|_| ()),
            "expected the start time",
        ),
        (
            "start time too large",
            decode_recording_start(b"99999999999999999999999").map(|_| ()),
            "start time",
        ),
        (
            "start time not UTF-8",
            decode_recording_start(&[0xff]).map(|_| ()),
            "not UTF-8",
        ),
        (
            "blackboard truncated map",
            bb_err(&[0x81, 0xa1]),
            "map of 1 entries at byte 1 but only 1 bytes left",
        ),
        (
            "blackboard truncated string",
            bb_err(&[0x81, 0xa4, b'M', 0xc0]),
            "truncated: 4 bytes needed",
        ),
        (
            "blackboard not a map",
            bb_err(&[0x93, 1, 2, 3]),
            "expected a map of blackboards",
        ),
        (
            "blackboard entry not a map",
            bb_err(&[0x81, 0xa1, b'M', 0x05]),
            "blackboard \"M\" is a number",
        ),
        (
            "blackboard key not a string",
            bb_err(&[0x81, 0x01, 0xc0]),
            "map key",
        ),
        (
            "blackboard huge array",
            bb_err(&[0xdd, 0xff, 0xff, 0xff, 0xff]),
            "only 0 bytes left",
        ),
        (
            "blackboard trailing bytes",
            bb_err(&[0xc0, 0xc0]),
            "1 bytes after the value",
        ),
        ("blackboard 0xc1", bb_err(&[0xc1]), "never used"),
        (
            "blackboard extension",
            bb_err(&[0xd4, 1, 2]),
            "extension type",
        ),
        (
            "blackboard deep",
            bb_err(&[0x91; 200]),
            "nested deeper than 128",
        ),
        (
            "blackboard NaN",
            bb_err(&[0xcb, 0x7f, 0xf8, 0, 0, 0, 0, 0, 0]),
            "no JSON form",
        ),
        ("hooks not JSON", decode_hooks(b"[").map(|_| ()), "not JSON"),
        (
            "hooks not an array",
            decode_hooks(b"{}").map(|_| ()),
            "not a JSON array",
        ),
        (
            "hook without uid",
            decode_hooks(br#"[{"position":0}]"#).map(|_| ()),
            "hook without \"uid\"",
        ),
        (
            "hook uid too big",
            decode_hooks(br#"[{"uid":70000,"position":0}]"#).map(|_| ()),
            "16-bit",
        ),
        (
            "breakpoint uid not a number",
            decode_breakpoint_reached(&[&[2, b'N', 0, 0, 0, 0][..], &b"x1"[..]]).map(|_| ()),
            "not a 16-bit",
        ),
        (
            "breakpoint without uid",
            decode_breakpoint_reached(&[&[2, b'N', 0, 0, 0, 0][..]]).map(|_| ()),
            "without its payload",
        ),
        (
            "request of 5 bytes",
            decode_request(&[&[2, b'T', 0, 0, 0][..]]).map(|_| ()),
            "request header is 5 bytes",
        ),
        (
            "request type Q",
            decode_request(&[&[2, b'Q', 0, 0, 0, 0][..]]).map(|_| ()),
            "unknown request type byte 0x51",
        ),
        (
            "recording without payload",
            decode_request(&[&[2, b'r', 0, 0, 0, 0][..]]).map(|_| ()),
            "without its payload",
        ),
        (
            "status with payload",
            decode_request(&[&[2, b'S', 0, 0, 0, 0][..], &b"x"[..]]).map(|_| ()),
            "with 2 frames",
        ),
    ];
    for (name, r, want) in payloads {
        match r {
            Ok(()) => panic!("{name}: accepted"),
            Err(e) => assert!(e.to_string().contains(want), "{name}: {e}"),
        }
    }
}

#[test]
fn well_formed_payloads_decode_and_encode_back() {
    // The STATUS reply behaviortreepy gave for a 7-node tree after three ticks (captured with pyzmq).
    let status = [
        1, 0, 12, 2, 0, 12, 3, 0, 12, 7, 0, 12, 4, 0, 12, 5, 0, 13, 6, 0, 12,
    ];
    let states = decode_status(&status).unwrap();
    assert_eq!(
        states[5],
        NodeState {
            uid: 5,
            status: NodeStatus::Idle,
            idle_from: Some(NodeStatus::Failure)
        }
    );
    assert_eq!(protocol::encode_status(&states), status);
    let ts = [
        Transition {
            time_us: 0,
            uid: 1,
            status: NodeStatus::Running,
        },
        Transition {
            time_us: (1 << 48) - 1,
            uid: 65535,
            status: NodeStatus::Skipped,
        },
    ];
    let bytes = protocol::encode_transitions(&ts);
    assert_eq!(bytes.len(), 18);
    assert_eq!(decode_transitions(&bytes).unwrap(), ts);
    // behaviortreepy's blackboard reply for two empty blackboards.
    let bb = decode_blackboards(b"\x82\xa4Main\xc0\xa5subby\xc0").unwrap();
    assert_eq!(bb.len(), 2);
    assert!(bb["Main"].is_empty() && bb["subby"].is_empty());
    let v = serde_json::json!({"a": [1, -1, -100, 300, -40000, 5_000_000_000u64, 1.5, "x", null, true], "b": {}});
    assert_eq!(msgpack::decode(&msgpack::encode(&v)).unwrap(), v);
    assert_eq!(
        decode_recording_start(b"1797449175451208").unwrap(),
        1797449175451208
    );
}

/// Seeded mutations of the replies captured from behaviortreepy (`tests/groot2/replies/`, also in the
/// `groot2` fuzz corpus): bit flips,
/// cuts, inserted and overwritten bytes, other type bytes. The fuzz entry (every decoder and its round
/// trips) must neither panic nor fail a round trip on any of them.
#[test]
fn mutated_captured_replies_never_panic() {
    use bt_builder::exec::SplitMix64;
    let dir = root().join("tests/groot2/replies");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(
        files.len() >= 10,
        "{} files in {}",
        files.len(),
        dir.display()
    );
    let mut rng = SplitMix64::new(15);
    let types = b"TSBIRNUDAXrt?";
    let mut runs = 0;
    for f in &files {
        let original = std::fs::read(f).unwrap();
        bt_builder::fuzzing::groot2(&original);
        for _ in 0..4000 {
            let mut d = original.clone();
            for _ in 0..1 + rng.next_u64() % 3 {
                let at = if d.is_empty() {
                    0
                } else {
                    (rng.next_u64() as usize) % d.len()
                };
                match rng.next_u64() % 6 {
                    0 if !d.is_empty() => d[at] ^= 1 << (rng.next_u64() % 8),
                    1 => d.truncate(at),
                    2 => d.insert(at.min(d.len()), rng.next_u64() as u8),
                    3 if !d.is_empty() => d[at] = rng.next_u64() as u8,
                    4 if d.len() > 1 => d[1] = types[(rng.next_u64() as usize) % types.len()],
                    _ if d.len() > 22 => {
                        let n = 1 + (rng.next_u64() as usize) % 9;
                        let cut = (22 + (rng.next_u64() as usize) % (d.len() - 22)).min(d.len());
                        d.drain(cut..(cut + n).min(d.len()));
                    }
                    _ => {}
                }
            }
            bt_builder::fuzzing::groot2(&d);
            runs += 1;
        }
    }
    assert_eq!(runs, files.len() * 4000);
}

#[test]
fn monitor_polls_statuses_when_not_recording() {
    let (_, run) = served_run(TREE);
    let port = free_port_pair();
    let server = Groot2Server::start(&port.to_string(), &run.xml).unwrap();
    let options = MonitorOptions {
        use_recording: false,
        ..fast()
    };
    let monitor = Monitor::start(&format!("127.0.0.1:{port}"), options).unwrap();
    wait_until(Duration::from_secs(10), "a connection", || {
        matches!(
            monitor.state(),
            ConnectionState::Connected { recording: false }
        )
    });
    // Changes slower than the polls are all seen, each with its status before.
    let changes = script(&[2, 5, 9], 12);
    let mut got = Vec::new();
    for &(uid, to) in &changes {
        server.update(&[(uid, to)]);
        wait_until(Duration::from_secs(5), "the change", || {
            got.extend(monitor.take_transitions());
            got.last()
                .is_some_and(|t: &ObservedTransition| (t.uid, t.to) == (uid, to))
        });
    }
    let seen: Vec<(u16, NodeStatus)> = got.iter().map(|t| (t.uid, t.to)).collect();
    assert_eq!(seen, changes);
    // A change undone before the next poll is not seen: polling's limit, which recording does not have.
    server.update(&[(1, NodeStatus::Running), (1, NodeStatus::Idle)]);
    std::thread::sleep(Duration::from_millis(200));
    assert!(monitor.take_transitions().iter().all(|t| t.uid != 1));
    server.stop();
}

/// A stand-in publisher (pyzmq) that serves a two-node tree and refuses recording, as a publisher without
/// it would: the monitor falls back to polling STATUS and says so.
const REFUSING_PUBLISHER: &str = r#"
import struct, sys, zmq
sock = zmq.Context().socket(zmq.REP)
sock.bind("tcp://127.0.0.1:" + sys.argv[1])
print("ready", flush=True)
xml = b'<root BTCPP_format="4"><BehaviorTree ID="Main" _fullpath=""><Sequence name="s" _uid="1"><A name="a" _uid="2"/></Sequence></BehaviorTree></root>'
polls = 0
while True:
    frames = sock.recv_multipart()
    kind = chr(frames[0][1])
    head = frames[0][:6] + b"0123456789abcdef"
    if kind == "T":
        sock.send_multipart([head, xml])
    elif kind == "S":
        polls += 1
        sock.send_multipart([head, struct.pack("<HBHB", 1, 1 if polls > 20 else 0, 2, 0)])
    else:
        sock.send_multipart([b"error", b"Request not recognized"])
"#;

#[test]
fn monitor_falls_back_to_statuses_when_recording_is_refused() {
    let port = free_port_pair();
    let child = Command::new(python())
        .args(["-c", REFUSING_PUBLISHER, &port.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    let mut child = Reap(child);
    let out = lines_of(child.0.stdout.take().unwrap());
    wait_for(
        &out,
        "ready",
        Duration::from_secs(20),
        "the stand-in publisher",
    );
    let monitor = Monitor::start(&format!("127.0.0.1:{port}"), fast()).unwrap();
    wait_until(Duration::from_secs(10), "a connection", || {
        matches!(
            monitor.state(),
            ConnectionState::Connected { recording: false }
        )
    });
    let mut got = Vec::new();
    wait_until(Duration::from_secs(10), "the root starting", || {
        got.extend(monitor.take_transitions());
        !got.is_empty()
    });
    assert_eq!(
        (got[0].uid, got[0].path.as_str(), got[0].from, got[0].to),
        (1, "s", NodeStatus::Idle, NodeStatus::Running)
    );
    let errors = monitor.take_errors();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("recording is not supported")),
        "{errors:?}"
    );
}

#[test]
fn server_statuses_can_be_set_without_transitions() {
    let (_, run) = served_run(TREE);
    let port = free_port_pair();
    let server = Groot2Server::start(&port.to_string(), &run.xml).unwrap();
    let mut client =
        bt_builder::groot2::Client::connect(&format!("127.0.0.1:{port}"), Duration::from_secs(5))
            .unwrap();
    client.start_recording().unwrap();
    server.update(&[(2, NodeStatus::Running)]);
    server.set_statuses(&[NodeState {
        uid: 3,
        status: NodeStatus::Idle,
        idle_from: Some(NodeStatus::Failure),
    }]);
    let (_, states) = client.status().unwrap();
    assert_eq!(states[1].status, NodeStatus::Running);
    assert_eq!(states[2].byte(), 13);
    let (id, ts) = client.transitions().unwrap();
    assert_eq!(id, server.tree_id());
    assert_eq!(
        ts.iter().map(|t| (t.uid, t.status)).collect::<Vec<_>>(),
        [(2, NodeStatus::Running)]
    );
    // Requests BT.CPP's publisher refuses, refused the same way.
    let e = client
        .request(RequestType::ToggleRecording, Some(b"pause"))
        .unwrap_err();
    assert!(e.to_string().contains("'start' or 'stop'"), "{e}");
    let e = client
        .insert_hooks(&[protocol::Hook::breakpoint(2)])
        .unwrap_err();
    assert!(
        e.to_string().contains("breakpoints are not supported"),
        "{e}"
    );
    assert_eq!(client.hooks().unwrap().1, Vec::new());
    client.remove_all_hooks().unwrap();
    client.stop_recording().unwrap();
    server.stop();
    // A stopped server: the next request times out and the connection is closed.
    let e = client.status().unwrap_err();
    assert!(
        matches!(
            e,
            bt_builder::groot2::ClientError::Timeout(_)
                | bt_builder::groot2::ClientError::Transport(_)
        ),
        "{e}"
    );
    assert_eq!(
        client.status().unwrap_err(),
        bt_builder::groot2::ClientError::Closed
    );
}

#[test]
fn monitor_says_when_a_slow_poll_lost_btcpp_transitions() {
    let dir = std::env::temp_dir().join(format!("bt-groot2-slow-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let port = free_port_pair();
    let (mut publisher, _out) = start_publisher(port, &dir.join("slow.btlog"), 0, &["--forever"]);
    // BT.CPP keeps 1,000 transitions; this tree makes more than that between two polls 1.5 s apart.
    let options = MonitorOptions {
        poll_interval: Duration::from_millis(1500),
        blackboard_interval: None,
        ..fast()
    };
    let monitor = Monitor::start(&format!("127.0.0.1:{port}"), options).unwrap();
    let mut errors = Vec::new();
    let mut batch = Vec::new();
    wait_until(Duration::from_secs(15), "the warning and the batch", || {
        errors.extend(monitor.take_errors());
        batch.extend(monitor.take_transitions());
        errors
            .iter()
            .any(|e| e.contains("some were probably dropped"))
            && batch.len() >= 1000
    });
    drop(publisher.0.stdin.take());
    assert!(publisher.0.wait().unwrap().success());
    let _ = std::fs::remove_dir_all(&dir);
}
