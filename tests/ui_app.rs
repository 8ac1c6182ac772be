//! The real app driven headless with egui_kittest: panels, stepping, text edits, scene edits.

use bt_builder::exec::State;
use bt_builder::ui::{BtApp, ChatEntry, StartOptions};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

fn app() -> Harness<'static, BtApp> {
    Harness::builder()
        .with_size([1600.0, 960.0])
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::new())
        .build_eframe(|cc| {
            BtApp::new(
                cc,
                StartOptions {
                    no_session: true,
                    ..Default::default()
                },
            )
        })
}

#[test]
fn the_window_has_every_panel_on_the_cafe_demo() {
    let mut h = app();
    h.run_steps(3);
    for label in [
        "Chat",
        "Scene",
        "Tree (MDSL)",
        "▶ Play",
        "Step",
        "Step low-level",
        "⟲ Reset",
        "File",
        "Edit",
    ] {
        h.get_by_label(label);
    }
    h.get_by_label_contains("Tick 0");
    let doc = h.state().document();
    assert_eq!(doc.scene.name, "cafe");
    assert!(doc.text.contains("PourIntoBucket"));
    // The paper's tree: no error, one warning (the else ThrowAway after a failed ThrowAway).
    assert!(
        !bt_builder::verify::has_errors(&doc.findings)
            && doc.findings.len() == 1
            && doc.findings[0].severity == bt_builder::verify::Severity::Warning,
        "the demo tree has no error and one warning: {:?}",
        doc.findings
    );
}

#[test]
fn step_changes_node_states() {
    let mut h = app();
    h.run_steps(2);
    let before = h.state().run_state().unwrap().frames.len();
    h.get_by_label("Step").click();
    h.run_steps(2);
    let run = h.state().run_state().unwrap();
    assert_eq!(run.frames.len(), before + 1, "one tick");
    let root = h.state().document().tree().main_root().unwrap();
    assert_eq!(run.shown().states[root.0 as usize], Some(State::Running));
    h.get_by_label_contains("Tick 1");
    // Step low-level runs until the robot's step changes.
    h.get_by_label("Step low-level").click();
    h.run_steps(2);
    assert!(h.state().run_state().unwrap().frames.len() > before + 1);
}

#[test]
fn editing_the_text_changes_the_graphs_tree() {
    let mut h = app();
    h.run_steps(2);
    let text = h.state().document().text.clone();
    let nodes_before = h.state().document().tree().len();
    let editor = h.get_by_value(&text);
    editor.focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_value(&text).type_text("root {\n    sequence {\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n    }\n}\n");
    h.run_steps(2);
    let doc = h.state().document();
    assert_eq!(
        doc.tree().len(),
        3,
        "root, sequence, action (was {nodes_before})"
    );
    assert!(doc.text_error.is_none());
    // A text that does not parse keeps the last good tree and reports line and column.
    let now = doc.text.clone();
    h.get_by_value(&now).type_text("}}}");
    h.run_steps(2);
    let doc = h.state().document();
    assert_eq!(doc.tree().len(), 3, "the tree stays");
    let e = doc.text_error.as_ref().expect("an error");
    assert!(e.line >= 1 && e.col >= 1);
    h.get_by_label_contains("the graph shows the last valid tree");
}

#[test]
fn the_scene_editor_rejects_an_invalid_edit_and_keeps_the_old_value() {
    let mut h = app();
    h.run_steps(2);
    h.get_by_label("Scene").click();
    h.run_steps(2);
    let before = h.state().document().scene.environment.clone();
    // A relation naming an asset that does not exist.
    let mut v: serde_json::Value =
        serde_json::from_str(&h.state().document().scene.environment.to_json_string()).unwrap();
    v["location_asset_relations"]["trash_area"] = serde_json::json!(["dumpster"]);
    let bad = serde_json::to_string_pretty(&v).unwrap();
    *h.state_mut().scene_json_mut() = bad;
    h.run_steps(1);
    h.get_by_label("Apply").click();
    h.run_steps(2);
    assert_eq!(
        h.state().document().scene.environment,
        before,
        "the old environment stays"
    );
    assert!(
        h.state()
            .core()
            .scene_error()
            .is_some_and(|e| e.contains("dumpster")),
        "{:?}",
        h.state().core().scene_error()
    );
    h.get_by_label_contains("Not applied");
    // Malformed JSON is refused with its line and column.
    *h.state_mut().scene_json_mut() = "{ \"semantic_map_locations\": [".into();
    h.run_steps(1);
    h.get_by_label("Apply").click();
    h.run_steps(2);
    h.get_by_label_contains("Not applied");
    assert_eq!(h.state().document().scene.environment, before);
}

#[test]
fn the_session_autosaves_and_is_restored_on_the_next_launch() {
    let path = std::env::temp_dir().join(format!("bt-session-{}.json", std::process::id()));
    let _ = std::fs::remove_file(&path);
    // Only this test reads the variable: the others start with `no_session`.
    std::env::set_var("BT_BUILDER_SESSION", &path);
    let new_app = || {
        Harness::builder()
            .with_size([1400.0, 900.0])
            .build_eframe(|cc| {
                BtApp::new(
                    cc,
                    StartOptions {
                        first_launch_demo: true,
                        ..Default::default()
                    },
                )
            })
    };
    let demo_labels = |h: &Harness<'static, BtApp>| {
        h.state()
            .chat_entries()
            .iter()
            .filter(|e| matches!(e, ChatEntry::Info(t) if t.starts_with("Replayed from")))
            .count()
    };
    let mut h = new_app();
    // The first launch replays the demo conversation (its reply comes from a worker thread).
    for _ in 0..500 {
        h.step();
        if h.state()
            .chat_entries()
            .iter()
            .any(|e| matches!(e, ChatEntry::Accepted { .. }))
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert_eq!(demo_labels(&h), 1, "{:?}", h.state().chat_entries());
    let demo_chat = h.state().chat_entries().to_vec();
    h.run_steps(2);
    let edited = "root {\n    sequence {\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n    }\n}\n";
    let text = h.state().document().text.clone();
    h.get_by_value(&text).focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_value(&text).type_text(edited);
    // A few seconds of frames: the autosave runs two seconds after a change.
    let saved_edit = || {
        std::fs::read_to_string(&path)
            .is_ok_and(|t| t.contains("sequence {\\n        action [PickUp"))
    };
    for _ in 0..600 {
        h.step();
        if saved_edit() {
            break;
        }
    }
    assert!(path.exists(), "the session was written");
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(saved["tree_text"], edited);
    drop(h);
    // Next launch: the edited tree is back.
    let mut h = new_app();
    h.run_steps(2);
    assert_eq!(h.state().document().text, edited);
    assert_eq!(h.state().document().tree().len(), 3);
    h.get_by_label_contains("Restored the last session");
    // The restored session keeps its own conversation: the demo is not replayed again.
    h.run_steps(5);
    assert_eq!(h.state().chat_entries(), &demo_chat[..]);
    assert_eq!(demo_labels(&h), 1);
    std::env::remove_var("BT_BUILDER_SESSION");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn a_btcpp_log_opens_in_its_window_and_steps_through_transitions() {
    use bt_builder::appcore::Command;
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fuzz/corpus/btlog/234e31ca1fd94b24ddd6d6132292f090828aa803"
    ))
    .unwrap();
    let mut h = crate::support::app::app_with(crate::support::app::no_session());
    h.run_steps(2);
    h.state_mut()
        .send(Command::OpenFiles(vec![("robot.btlog".into(), bytes)]))
        .unwrap();
    h.run_steps(3);
    assert!(h
        .query_by_label_contains("BehaviorTree.CPP log: robot.btlog")
        .is_some());
    let before = h.state().core().log_view().unwrap().cursor;
    h.get_by_label("▶").click();
    h.run_steps(2);
    let after = h.state().core().log_view().unwrap().cursor;
    assert!(
        after > before || after == 0.0 && before == 0.0,
        "{before} -> {after}"
    );
    let first = h.state().core().log_view().unwrap().log().transitions[0].t;
    assert_eq!(
        after,
        first.max(before),
        "the cursor moved to the first transition"
    );
}
