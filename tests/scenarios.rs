//! The paper's diverse cafe scenarios (Wake et al. 2025, section "Building diverse BTs in cafe scenes"):
//! making coffee, wiping a table clean, taking cookies out of an oven. Each scene folder ships its
//! environment, action set, tree and experiment; here each tree must verify clean against its scene and run
//! to success in the simulator with ground-truth perception, meeting every criterion of the experiment.
//!
//! `SIM_DEBUG=1 cargo test --test integration scenarios -- --nocapture` prints every low-level step.

use bt_builder::actions::ActionSet;
use bt_builder::format::mdsl;
use bt_builder::scene::{validate, Scene};
use bt_builder::sim::{run_trial, Experiment, GroundTruth, Setup, TrialResult};
use bt_builder::tree::Tree;
use bt_builder::verify::verify;

fn scene_dir(name: &str) -> String {
    format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn load(name: &str) -> (Scene, Experiment) {
    let dir = scene_dir(name);
    let scene = Scene::load_dir(&dir).unwrap_or_else(|e| panic!("{name}: {e}"));
    let exp = Experiment::from_json_str(
        &std::fs::read_to_string(format!("{dir}/experiment.json")).unwrap(),
    )
    .unwrap_or_else(|e| panic!("{name}/experiment.json: {e}"));
    (scene, exp)
}

fn print_trace(r: &TrialResult) {
    if std::env::var("SIM_DEBUG").is_err() {
        return;
    }
    for line in r.trace.as_deref().unwrap_or("").lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        match v["type"].as_str() {
            Some("sim") if v["what"] != "started" => eprintln!(
                "{:>5} {:7.2} {:<50} {:<45} {:<15} {}",
                v["tick"],
                v["time"].as_f64().unwrap_or(0.0),
                v["action"].as_str().unwrap_or(""),
                v["step"].as_str().unwrap_or(""),
                v["what"].as_str().unwrap_or(""),
                v["detail"].as_str().unwrap_or("")
            ),
            Some("final") | Some("end") => eprintln!("{v}"),
            _ => {}
        }
    }
}

/// Runs `tree_text` in scene `name` with ground truth (seed 1) and returns the trial.
fn trial(scene: &Scene, exp: &Experiment, tree: &Tree, valid: bool) -> TrialResult {
    let setup = Setup::with_cafe_bot(scene.environment.clone(), scene.actions.clone()).unwrap();
    let r = run_trial(
        &setup,
        tree,
        valid,
        exp,
        Box::new(GroundTruth),
        1,
        1,
        20_000,
        true,
    )
    .unwrap();
    print_trace(&r);
    r
}

/// The shipped tree of scene `name`: the scene validates clean, the tree verifies clean, and one trial
/// meets every criterion with the root succeeded.
fn scenario(name: &str, tree_name: &str) {
    let (scene, exp) = load(name);
    let scene_findings = validate(&scene.environment);
    assert!(
        scene_findings.is_empty(),
        "{name}/environment.json: {:?}",
        scene_findings
            .iter()
            .map(|f| f.to_string())
            .collect::<Vec<_>>()
    );
    let file = scene
        .tree(tree_name)
        .unwrap_or_else(|| panic!("{name}: no tree {tree_name}"));
    let tree = mdsl::parse(&file.text).unwrap_or_else(|e| panic!("{name}/{tree_name}: {e}"));
    let findings = verify(&tree, &scene.actions, &scene.environment);
    assert!(
        findings.is_empty(),
        "{name}/{tree_name}: {:?}",
        findings.iter().map(|f| f.to_string()).collect::<Vec<_>>()
    );
    assert!(
        exp.criteria
            .iter()
            .any(|c| c.check == bt_builder::sim::Check::ValidTree),
        "{name}: the experiment judges the tree's validity"
    );
    assert!(
        exp.criteria.len() >= 3,
        "{name}: the experiment checks physical outcomes"
    );
    let r = trial(&scene, &exp, &tree, true);
    let unmet: Vec<&str> = exp
        .criteria
        .iter()
        .zip(&r.met)
        .filter(|(_, m)| !**m)
        .map(|(c, _)| c.name.as_str())
        .collect();
    assert!(unmet.is_empty(), "{name}: unmet {unmet:?}: {r:?}");
    assert_eq!(r.root, bt_builder::exec::State::Succeeded, "{r:?}");
    assert!(r.note.is_none(), "{r:?}");
}

#[test]
fn coffee_scenario_fills_a_cup_and_serves_it_on_the_table() {
    scenario("coffee", "make_coffee");
}

#[test]
fn wipe_scenario_wipes_the_table_clean_and_puts_the_cloth_back() {
    scenario("wipe", "wipe_table");
}

#[test]
fn cookies_scenario_takes_the_tray_out_and_closes_the_oven() {
    scenario("cookies", "take_out_cookies");
}

#[test]
fn scenario_actions_are_the_general_cafe_set() {
    let general = ActionSet::from_json5(
        &std::fs::read_to_string(format!(
            "{}/assets/actions/cafe_general.json5",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap(),
    )
    .unwrap();
    for name in ["coffee", "wipe", "cookies"] {
        let (scene, _) = load(name);
        for d in scene.actions.definitions() {
            let g = general
                .get(&d.name)
                .unwrap_or_else(|| panic!("{name}: {} is not in the general set", d.name));
            assert_eq!(d.kind, g.kind, "{name}: {}", d.name);
            assert_eq!(d.description, g.description, "{name}: {}", d.name);
            assert_eq!(d.preconditions, g.preconditions, "{name}: {}", d.name);
            assert_eq!(d.effects, g.effects, "{name}: {}", d.name);
            let arg_names = |d: &bt_builder::actions::Definition| {
                d.args.iter().map(|a| a.name.clone()).collect::<Vec<_>>()
            };
            assert_eq!(arg_names(d), arg_names(g), "{name}: {}", d.name);
        }
    }
}

#[test]
fn coffee_goal_check_wants_coffee_in_the_cup_not_just_a_cup_on_the_table() {
    // Serving the cup without brewing: the goal check must not accept an empty cup on the table.
    let (scene, exp) = load("coffee");
    let tree = mdsl::parse(
        r#"root {
            selector {
                action [GoalCheck, "the cup on the table contains coffee", "table_area"]
                retry [2] {
                    sequence {
                        sequence {
                            action [GoTo, "counter_area"]
                            action [PickUp, "cup", "counter", "counter_area"]
                            action [GoTo, "table_area"]
                            action [Place, "cup", "table", "table_area"]
                        }
                        action [GoalCheck, "the cup on the table contains coffee", "table_area"]
                    }
                }
            }
        }"#,
    )
    .unwrap();
    let r = trial(&scene, &exp, &tree, true);
    assert_eq!(r.root, bt_builder::exec::State::Failed, "{r:?}");
    // The cup did reach the table, empty.
    assert_eq!(r.met, [true, false, false, true], "{r:?}");
    let trace = r.trace.unwrap();
    assert!(
        trace.contains("cup_1 is on the table; cup_1 is empty"),
        "the reason says why (where the cup is, and that it is empty)"
    );
}

#[test]
fn cookies_in_a_closed_oven_are_not_found() {
    let (scene, exp) = load("cookies");
    let tree = mdsl::parse(
        r#"root {
            sequence {
                action [GoTo, "oven_area"]
                action [PickUp, "cookie_tray", "oven", "oven_area"]
            }
        }"#,
    )
    .unwrap();
    let r = trial(&scene, &exp, &tree, true);
    assert_eq!(r.root, bt_builder::exec::State::Failed, "{r:?}");
    assert!(
        r.trace
            .unwrap()
            .contains("object not found: the oven is closed"),
        "the reason says why"
    );
}

#[test]
fn wiping_without_a_cloth_in_hand_leaves_the_table_dirty() {
    let (scene, exp) = load("wipe");
    let tree = mdsl::parse(
        r#"root {
            sequence {
                action [GoTo, "table_area"]
                action [Wipe, "cloth", "table", "table_area"]
            }
        }"#,
    )
    .unwrap();
    let r = trial(&scene, &exp, &tree, true);
    assert_eq!(r.root, bt_builder::exec::State::Failed, "{r:?}");
    assert!(!r.met[2], "the table is still dirty: {r:?}");
}
