//! The egui-free app core driven by commands alone, as the panels, the browser handle and the UI tests
//! drive it: edits, undo, derived state rebuilt from revisions, breakpoints that follow their node, the
//! conversation from a recording, "run this version", and the world-state view of a finished run.

use crate::support::net::free_port_pair;
use bt_builder::appcore::{world_view, AppCore, ChatEntry, Command, ProviderKind, StartOptions};
use bt_builder::tree::NodeId;
use std::time::{Duration, Instant};

fn core() -> AppCore {
    AppCore::new(&StartOptions {
        no_session: true,
        ..Default::default()
    })
}

/// The node whose call is `name`.
fn by_call(core: &AppCore, name: &str) -> NodeId {
    let tree = core.document().tree();
    tree.ids()
        .find(|&id| tree.node(id).kind.call().is_some_and(|c| c.name == name))
        .unwrap_or_else(|| panic!("no node {name}"))
}

/// Polls the core (as frames do) until `done` or 20 s pass.
fn poll_until(core: &mut AppCore, done: impl Fn(&AppCore) -> bool) {
    let start = Instant::now();
    let mut t = 0.0;
    while !done(core) {
        assert!(start.elapsed() < Duration::from_secs(20), "timed out");
        t += 0.016;
        core.poll(t, 0.016);
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_text_edit_rebuilds_the_run_and_undo_restores_the_tree() {
    let mut c = core();
    let before = c.document().text.clone();
    let tree_before = c.document().tree().clone();
    c.apply(Command::StepTicks(5)).unwrap();
    assert_eq!(c.run().unwrap().shown().tick, 5);
    let edited = before.replacen("sequence {", "sequence {\n            wait [10]", 1);
    assert_ne!(edited, before);
    c.apply(Command::SetTreeText(edited)).unwrap();
    // The tree changed, so the run is a fresh one of the new tree.
    assert_eq!(c.run().unwrap().shown().tick, 0);
    assert!(c.document().text.contains("wait [10]"));
    c.apply(Command::Undo).unwrap();
    // The same tree (the text is printed again, so the file's comment is not part of it).
    assert!(c.document().tree().same_structure(&tree_before));
    assert!(!c.document().text.contains("wait [10]"));
    // A text that does not parse keeps the tree and says where.
    c.apply(Command::SetTreeText("root { sequence {".into()))
        .unwrap();
    assert!(c.document().text_error.is_some());
    assert!(c.document().tree().all_preorder().len() > 3);
}

#[test]
fn a_breakpoint_stays_on_its_node_when_a_sibling_is_inserted_before_it() {
    let mut c = core();
    let pick = by_call(&c, "PickUp");
    c.apply(Command::ToggleBreakpoint(pick)).unwrap();
    let text = c.document().text.clone();
    let line = text
        .lines()
        .find(|l| l.contains("action [PickUp"))
        .unwrap()
        .to_string();
    let indent: String = line.chars().take_while(|c| c.is_whitespace()).collect();
    let edited = text.replacen(&line, &format!("{indent}wait [5]\n{line}"), 1);
    c.apply(Command::SetTreeText(edited)).unwrap();
    assert!(c.document().text.contains("wait [5]"));
    let bp: Vec<NodeId> = c.breakpoints().iter().copied().collect();
    assert_eq!(bp.len(), 1);
    let node = c.document().tree().node(bp[0]);
    assert_eq!(
        node.kind.call().map(|k| k.name.as_str()),
        Some("PickUp"),
        "the breakpoint is still on PickUp"
    );
    // And the run pauses there.
    c.apply(Command::SetPlaying(true)).unwrap();
    poll_until(&mut c, |c| !c.run().unwrap().playing);
    assert!(
        c.run()
            .unwrap()
            .paused_because
            .as_deref()
            .unwrap_or("")
            .contains("breakpoint"),
        "{:?}",
        c.run().unwrap().paused_because
    );
}

#[test]
fn refused_commands_say_why_and_change_nothing() {
    let mut c = core();
    let text = c.document().text.clone();
    let e = c
        .apply(Command::OpenBuiltinScene("moon".into()))
        .unwrap_err();
    assert!(e.contains("moon"), "{e}");
    let e = c
        .apply(Command::ApplySceneJson("{ not json".into()))
        .unwrap_err();
    assert!(e.starts_with("Not applied"), "{e}");
    assert_eq!(c.scene_error(), Some(e.as_str()));
    let e = c.apply(Command::AnswerPerson(true)).unwrap_err();
    assert!(e.contains("no visual check"), "{e}");
    assert_eq!(c.document().text, text);
}

#[test]
fn the_recorded_conversation_becomes_a_version_that_runs_after_confirmation() {
    let mut c = core();
    let mut s = c.chat().settings.clone();
    s.provider = ProviderKind::Replay(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenes/cafe/replays/clear_cups.json"
        )
        .into(),
    );
    c.apply(Command::SetModelSettings(Box::new(s))).unwrap();
    let json = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/cafe/replays/clear_cups.json"
    ))
    .unwrap();
    let instruction = bt_builder::scene::builtin::recorded_instruction(&json).unwrap();
    c.apply(Command::SendChat(instruction)).unwrap();
    poll_until(&mut c, |c| {
        c.chat()
            .entries
            .iter()
            .any(|e| matches!(e, ChatEntry::Accepted { .. } | ChatEntry::Error(_)))
    });
    assert!(
        c.chat()
            .entries
            .iter()
            .any(|e| matches!(e, ChatEntry::Accepted { version: 0, .. })),
        "{:?}",
        c.chat().entries
    );
    // A hand edit, then "Run this version": version 1 is back and runs from the start.
    let v1 = c.document().text.clone();
    c.apply(Command::SetTreeText(v1.replacen(
        "sequence {",
        "sequence {\n            wait [3]",
        1,
    )))
    .unwrap();
    assert_ne!(c.document().text, v1);
    c.apply(Command::RunVersion(0)).unwrap();
    assert_eq!(c.document().text, v1);
    assert!(c.run().unwrap().playing);
    assert_eq!(c.run().unwrap().shown().tick, 0);
    assert!(c.apply(Command::RunVersion(7)).is_err());
}

#[test]
fn the_world_view_of_a_finished_cafe_run_has_the_cups_in_the_trash() {
    let mut c = core();
    let start = c.run().unwrap();
    let v0 = world_view(start.run.world(), &start.shown().snapshot);
    let on_table: Vec<&str> = v0
        .assets
        .iter()
        .find(|a| a.name == "table")
        .map(|a| a.on.iter().map(String::as_str).collect())
        .unwrap();
    assert!(
        on_table.len() >= 2,
        "cups on the table at the start: {v0:?}"
    );
    assert!(
        v0.objects.iter().any(|o| o.liquid > 0.0),
        "one holds coffee"
    );
    for _ in 0..100 {
        if c.run().unwrap().finished() {
            break;
        }
        c.apply(Command::StepTicks(100)).unwrap();
    }
    let r = c.run().unwrap();
    assert!(r.finished());
    let v = world_view(r.run.world(), &r.shown().snapshot);
    let table = v.assets.iter().find(|a| a.name == "table").unwrap();
    assert!(table.on.is_empty(), "{v:?}");
    assert!(v.held.is_none());
    for name in on_table {
        let o = v.objects.iter().find(|o| o.name == name).unwrap();
        assert!(o.place.contains("trash"), "{name}: {}", o.place);
    }
    // Scrubbing back shows the start again.
    c.apply(Command::ShowFrame(0)).unwrap();
    let r = c.run().unwrap();
    assert_eq!(world_view(r.run.world(), &r.shown().snapshot), v0);
}

#[test]
fn undo_and_redo_walk_tree_and_scene_edits_in_the_order_they_were_made() {
    let mut c = core();
    let env0 = c.document().scene.environment.to_json_string();
    // A scene edit: the environment with one more location.
    let mut v: serde_json::Value = serde_json::from_str(&env0).unwrap();
    let locs = v
        .pointer_mut("/semantic_map_locations")
        .and_then(|l| l.as_object_mut())
        .expect("the cafe names its locations");
    let first = locs.values().next().unwrap().clone();
    locs.insert("window_area".into(), first);
    let env1 = serde_json::to_string_pretty(&v).unwrap();
    c.apply(Command::ApplySceneJson(env1)).unwrap();
    let with_location = c.document().scene.environment.to_json_string();
    assert!(with_location.contains("window_area"));
    // Then a tree edit.
    let text = c.document().text.clone();
    c.apply(Command::SetTreeText(text.replacen(
        "sequence {",
        "sequence {\n            wait [7]",
        1,
    )))
    .unwrap();
    assert!(c.document().text.contains("wait [7]"));
    assert!(c.can_undo());
    c.apply(Command::Undo).unwrap();
    assert!(
        !c.document().text.contains("wait [7]"),
        "the tree edit first"
    );
    assert!(c
        .document()
        .scene
        .environment
        .to_json_string()
        .contains("window_area"));
    c.apply(Command::Undo).unwrap();
    assert_eq!(
        c.document().scene.environment.to_json_string(),
        env0,
        "then the scene edit"
    );
    assert!(c.can_redo());
    c.apply(Command::Redo).unwrap();
    assert_eq!(
        c.document().scene.environment.to_json_string(),
        with_location
    );
    c.apply(Command::Redo).unwrap();
    assert!(c.document().text.contains("wait [7]"));
    assert!(!c.can_redo());
}

/// A real BehaviorTree.CPP 4.8 FileLogger2 file kept in the fuzz corpus (a 42-node tree ticked to the
/// end, written by tests/btcpp/log_btcpp.py through PyPI behaviortreepy).
const REAL_BTLOG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/fuzz/corpus/btlog/234e31ca1fd94b24ddd6d6132292f090828aa803"
);

#[test]
fn a_btcpp_log_opens_for_replay_with_scrubbing_steps_filters_and_statistics() {
    let mut c = core();
    let bytes = std::fs::read(REAL_BTLOG).unwrap();
    c.apply(Command::OpenFiles(vec![(
        "robot.btlog".into(),
        bytes.clone(),
    )]))
    .unwrap();
    let v = c.log_view().expect("the log is open");
    assert!(v.log().nodes.len() >= 30, "{}", v.log().nodes.len());
    let n = v.log().transitions.len();
    assert!(n > 50, "{n}");
    // At the start every node is IDLE; stepping goes to the first transition's time.
    assert!(v
        .statuses()
        .iter()
        .all(|(_, s)| *s == bt_builder::btlog::Status::Idle));
    let first = v.log().transitions[0].clone();
    c.apply(Command::LogStep(true)).unwrap();
    let v = c.log_view().unwrap();
    assert_eq!(v.cursor, first.t);
    let s = v.statuses();
    assert_eq!(
        s.iter().find(|(u, _)| *u == first.uid).unwrap().1,
        first.to,
        "the node of the first transition has its new status"
    );
    // At the end the statuses are each node's last transition.
    let end = v.log().end();
    c.apply(Command::LogCursor(end + 10.0)).unwrap();
    let v = c.log_view().unwrap();
    assert_eq!(v.cursor, end, "the cursor stays inside the log");
    for (uid, status) in v.statuses() {
        if let Some(last) = v.log().transitions.iter().rev().find(|t| t.uid == uid) {
            assert_eq!(status, last.to, "uid {uid}");
        }
    }
    // A filter by a node's name and a time window narrows transitions and statistics alike.
    let name = v.log().nodes[v.log().nodes.len() / 2].name.clone();
    c.apply(Command::LogFilter {
        node: name.clone(),
        from: Some(0.0),
        to: Some(end),
    })
    .unwrap();
    let v = c.log_view().unwrap();
    assert!(v.filtered().all(|t| t.path.contains(&name)));
    assert!(v.filtered().count() < n);
    let stats = v.stats();
    assert!(!stats.is_empty() && stats.iter().all(|s| s.path.contains(&name)));
    c.apply(Command::CloseLog).unwrap();
    assert!(c.log_view().is_none());
    // A cut file still opens with its whole records; garbage is refused with the reason.
    c.apply(Command::OpenLog {
        name: "cut.btlog".into(),
        bytes: bytes[..bytes.len() - 4].to_vec(),
    })
    .unwrap();
    assert!(c.log_view().unwrap().log().truncated.is_some());
    let e = c
        .apply(Command::OpenLog {
            name: "junk.btlog".into(),
            bytes: b"BTCPP4-FileLogger2\x01\xff\xff\xff\xff".to_vec(),
        })
        .unwrap_err();
    assert!(e.contains("junk.btlog"), "{e}");
}

#[test]
fn the_session_keeps_an_edited_environment_and_never_an_unedited_one() {
    let mut c = core();
    assert_eq!(c.session().environment, None, "nothing edited yet");
    let mut v: serde_json::Value =
        serde_json::from_str(&c.document().scene.environment.to_json_string()).unwrap();
    let locs = v["semantic_map_locations"].as_object_mut().unwrap();
    let first = locs.values().next().unwrap().clone();
    locs.insert("door_area".into(), first);
    c.apply(Command::ApplySceneJson(v.to_string())).unwrap();
    let kept = c
        .session()
        .environment
        .expect("the edited environment is kept");
    assert!(kept.contains("door_area"));
    // What the session holds reads back as the same environment.
    let back = bt_builder::scene::Environment::from_json_str(&kept).unwrap();
    assert_eq!(back, c.document().scene.environment);
    // A newly opened scene is unedited again.
    c.apply(Command::OpenBuiltinScene("wipe".into())).unwrap();
    assert_eq!(c.session().environment, None);
}

#[test]
fn save_environment_writes_the_scene_folders_file_atomically() {
    let dir = std::env::temp_dir().join(format!("bt-core-save-env-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let src = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cafe");
    for f in ["environment.json", "actions.json5"] {
        std::fs::copy(format!("{src}/{f}"), dir.join(f)).unwrap();
    }
    let mut c = core();
    c.apply(Command::OpenPath(dir.clone())).unwrap();
    assert_eq!(c.document().scene_dir.as_deref(), Some(dir.as_path()));
    let mut v: serde_json::Value =
        serde_json::from_str(&c.document().scene.environment.to_json_string()).unwrap();
    let locs = v["semantic_map_locations"].as_object_mut().unwrap();
    let first = locs.values().next().unwrap().clone();
    locs.insert("porch_area".into(), first);
    c.apply(Command::ApplySceneJson(v.to_string())).unwrap();
    assert!(c.session().environment.is_some());
    c.apply(Command::SaveEnvironment(None)).unwrap();
    let written = std::fs::read_to_string(dir.join("environment.json")).unwrap();
    assert!(written.contains("porch_area"));
    assert_eq!(
        c.session().environment,
        None,
        "saved: the session need not keep it"
    );
    // The folder opens again with the edit.
    let mut again = core();
    again.apply(Command::OpenPath(dir.clone())).unwrap();
    assert!(again
        .document()
        .scene
        .environment
        .to_json_string()
        .contains("porch_area"));
    // A built-in scene has no folder: saving says where to choose one.
    let mut b = core();
    let e = b.apply(Command::SaveEnvironment(None)).unwrap_err();
    assert!(e.contains("choose one"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_app_watches_a_live_btcpp_tree_over_the_groot2_protocol() {
    use bt_builder::btlog::Status;
    use bt_builder::exec::{Executor, Options};
    use bt_builder::format::{btcpp, mdsl};
    use bt_builder::groot2::{Groot2Server, NodeStatus, ServedRun};
    let tree = mdsl::parse(
        "root {\n    sequence {\n        action [MoveTo, \"table_area\"]\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n    }\n}\n",
    )
    .unwrap();
    let exec = Executor::new(&tree, Options::seeded(1)).unwrap();
    let run = ServedRun::new(&tree, &exec, &btcpp::ExportOptions::default()).unwrap();
    let port = free_port_pair();
    let server = Groot2Server::start(&port.to_string(), &run.xml).unwrap();
    let mut c = core();
    c.apply(Command::ConnectBtcpp(format!("127.0.0.1:{port}")))
        .unwrap();
    // The tree arrives, then every change the server publishes.
    poll_until(&mut c, |c| {
        c.log_view().is_some_and(|v| v.log().nodes.len() >= 3)
            && c.live()
                .is_some_and(|l| l.state.starts_with("connected: every"))
    });
    let uids: Vec<u16> = c
        .log_view()
        .unwrap()
        .log()
        .nodes
        .iter()
        .map(|n| n.uid)
        .collect();
    let changes: Vec<(u16, NodeStatus)> = uids
        .iter()
        .flat_map(|&u| [(u, NodeStatus::Running), (u, NodeStatus::Success)])
        .collect();
    server.update(&changes);
    poll_until(&mut c, |c| {
        c.log_view().unwrap().log().transitions.len() >= changes.len()
    });
    let v = c.log_view().unwrap();
    assert_eq!(v.log().transitions.len(), changes.len());
    for (t, (uid, to)) in v.log().transitions.iter().zip(&changes) {
        assert_eq!(t.uid, *uid);
        assert_eq!(t.to.name(), to.name());
    }
    // The cursor follows the newest transition: every node shows SUCCESS.
    assert!(v.statuses().iter().all(|(_, s)| *s == Status::Success));
    c.apply(Command::CloseLog).unwrap();
    assert!(c.live().is_none() && c.log_view().is_none());
    server.stop();
}
