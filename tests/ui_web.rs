//! The app's side of the browser build, driven natively: built-in scenes by name, demo links, and the
//! handle API the web entry's JavaScript handle calls (load a scene or tree, step, play, read the state).

use bt_builder::appcore::{AppCore, Command};
use bt_builder::ui::{BtApp, ProviderKind, StartOptions};

fn app() -> BtApp {
    BtApp::with_gpu(
        false,
        StartOptions {
            no_session: true,
            ..Default::default()
        },
    )
}

#[test]
fn ui_web_every_builtin_scene_opens_by_name_with_its_tree() {
    let mut a = app();
    let names = AppCore::builtin_scene_names();
    assert_eq!(names, vec!["cafe", "coffee", "wipe", "cookies"]);
    let trees: serde_json::Value =
        serde_json::from_str(&AppCore::builtin_scene_trees_json()).unwrap();
    for name in names {
        a.send(Command::OpenBuiltinScene(name.into())).unwrap();
        let s = a.run_summary();
        assert_eq!(s.scene, name);
        assert_eq!(s.root, "ready", "{name}: a fresh run");
        assert!(s.errors.is_empty(), "{name}: {:?}", s.errors);
        // No errors; the cafe's paper tree has one warning (the else ThrowAway after a failed ThrowAway).
        let findings = &a.document().findings;
        assert!(
            !bt_builder::verify::has_errors(findings)
                && findings.len() == usize::from(name == "cafe")
                && findings
                    .iter()
                    .all(|f| f.severity == bt_builder::verify::Severity::Warning),
            "{name}: its tree has no error: {findings:?}"
        );
        let tree = trees[name][0].as_str().unwrap();
        assert_eq!(s.tree.as_deref(), Some(format!("{tree}.mdsl").as_str()));
        a.send(Command::OpenSceneTree(tree.into())).unwrap();
        assert!(
            !a.document().is_dirty(),
            "a built-in tree is not an unsaved change"
        );
    }
    let e = a
        .send(Command::OpenBuiltinScene("moon".into()))
        .unwrap_err();
    assert!(e.contains("cafe, coffee, wipe, cookies"), "{e}");
    let e = a.send(Command::OpenSceneTree("nope".into())).unwrap_err();
    assert!(e.contains("take_out_cookies"), "{e}");
}

#[test]
fn ui_web_stepping_through_the_handle_reaches_success() {
    let mut a = app();
    a.send(Command::OpenBuiltinScene("wipe".into())).unwrap();
    assert_eq!(a.step_ticks(5), 5);
    let s = a.run_summary();
    assert_eq!(s.root, "running");
    assert!(!s.playing);
    assert!(s.nodes.iter().filter(|n| n.state == "running").count() >= 2);
    assert!(s.nodes.iter().all(|n| !n.label.is_empty()));
    let mut last = 5;
    while !a.run_summary().finished {
        let t = a.step_ticks(100);
        assert!(t > last && t < 5_000, "the run moves on: tick {t}");
        last = t;
    }
    let s = a.run_summary();
    assert_eq!(s.root, "succeeded", "{:?}", s.errors);
    assert_eq!(s.nodes[0].state, "succeeded");
    // Play starts a finished run over.
    a.send(Command::SetPlaying(true)).unwrap();
    let s = a.run_summary();
    assert!(s.playing && s.tick == 0 && s.root == "ready");
    a.send(Command::SetPlaying(false)).unwrap();
    assert!(!a.run_summary().playing);
}

#[test]
fn ui_web_a_demo_link_picks_scene_tree_speed_and_starts_playback() {
    let mut a = app();
    let problems = a.apply_query("?scene=coffee&tree=make_coffee&autoplay=1&speed=16&seed=3");
    assert!(problems.is_empty(), "{problems:?}");
    let s = a.run_summary();
    assert_eq!(s.scene, "coffee");
    assert_eq!(s.tree.as_deref(), Some("make_coffee.mdsl"));
    assert!(s.playing);
    assert_eq!(a.run_state().unwrap().speed, 16.0);
    assert_eq!(a.run_state().unwrap().seed, 3);

    // A link that opens a scene and plays it, without a seed: the run that plays is the new tree's.
    let problems = a.apply_query("?scene=wipe&tree=wipe_table&autoplay=1");
    assert!(problems.is_empty(), "{problems:?}");
    let s = a.run_summary();
    assert_eq!(s.scene, "wipe");
    assert!(s.playing, "autoplay plays the opened tree");

    let problems = a.apply_query("scene=moon&bogus=1");
    assert_eq!(problems.len(), 2, "{problems:?}");
    assert!(a.core().status().contains("moon"), "{}", a.core().status());
    assert_eq!(a.run_summary().scene, "wipe", "a bad link leaves the scene");

    let o = AppCore::start_options_for_query("?scene=cookies&session=0");
    assert_eq!(
        o.scene.as_deref(),
        Some(std::path::Path::new("scenes/cookies"))
    );
    assert!(o.no_session);
    let o = AppCore::start_options_for_query("?scene=moon");
    assert!(o.scene.is_none() && !o.no_session);
}

#[test]
fn ui_web_a_tree_text_that_does_not_parse_is_refused_and_the_tree_stays() {
    let mut a = app();
    let before = a.document().text.clone();
    let e = a
        .send(Command::OpenTreeText {
            name: String::new(),
            text: "root { sequence {".into(),
        })
        .unwrap_err();
    assert!(e.contains("unchanged"), "{e}");
    assert_eq!(a.document().text, before);
    a.send(Command::OpenTreeText {
        name: String::new(),
        text: "root {\n    wait [100]\n}\n".into(),
    })
    .unwrap();
    assert_eq!(a.run_summary().nodes.len(), 2);
    assert!(a.document().editor.can_undo(), "loading a text is undoable");
}

#[test]
fn ui_web_the_offline_demo_replays_the_builtin_recording() {
    let mut a = app();
    a.send(Command::UseBuiltinReplay).unwrap();
    match &a.core().chat().settings.provider {
        ProviderKind::Replay(p) => assert_eq!(p, "scenes/cafe/replays/clear_cups.json"),
        other => panic!("replay provider expected, got {other:?}"),
    }
    assert!(
        a.chat_input_mut()
            .starts_with("Throw away all cups on the table."),
        "{}",
        a.chat_input_mut()
    );
}
