//! The paper's published file layout: a folder found by its environment JSON and node-definition JSON5
//! under their own names, the default world derived without a simulation block, the robot mapping's
//! argument addressing (name, alias, position, role), `current_loc`, and the paper's tree run on such a
//! folder. The folder `tests/published/` is written here in the published files' shape (no copy of them).

use super::support::cli::{bt, out};
use bt_builder::actions::ActionSet;
use bt_builder::exec::State;
use bt_builder::format::mdsl;
use bt_builder::scene::{
    self, default_asset_body, derive_simulation, pick_scene_file, validate, Environment, Scene,
    SceneError, SceneFileKind, Severity, STAND_OFF,
};
use bt_builder::sim::{Setup, SimRun, SkillMap, StepKind};
use bt_builder::tree::{Arg, Call};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/published")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bt-published-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn copy_fixture(to: &Path) {
    for f in ["environment_data_x.json", "node_definitions_x.json5"] {
        std::fs::copy(fixture().join(f), to.join(f)).unwrap();
    }
}

fn env_of(v: Value) -> Environment {
    Environment::from_json_str(&v.to_string()).expect("valid JSON")
}

fn yaw(q: [f64; 4]) -> f64 {
    scene::yaw_of(q)
}

#[test]
fn a_folder_of_published_files_is_a_scene() {
    let files = scene::find_scene_files(fixture()).unwrap();
    assert!(files.environment.ends_with("environment_data_x.json"));
    assert!(files.actions.ends_with("node_definitions_x.json5"));
    let s = Scene::load_dir(fixture()).unwrap();
    assert_eq!(s.name, "published");
    let env = &s.environment;
    assert!(
        !env.wrapped,
        "the published form has no \"environment\" wrapper"
    );
    assert!(env.simulation.is_none() && env.derives_world());
    assert_eq!(env.object_names(), ["mug"]);
    assert_eq!(env.asset_names(), ["desk", "waste_bin", "pail_bucket"]);
    let mug = env
        .objects_metadata
        .as_ref()
        .unwrap()
        .metadata("mug")
        .unwrap();
    assert!(mug.situations.get("right situation").is_some());
    let desk = env
        .assets_metadata
        .as_ref()
        .unwrap()
        .metadata("desk")
        .unwrap();
    let d = desk.situations.get("default situation").unwrap();
    assert_eq!(d.nav_position, None);
    assert_eq!(d.extra.get("nav_position"), Some(&Value::Null));
    assert!(d.extra.get("TODO").is_some_and(Value::is_string));
    assert_eq!(d.bring_frame.as_deref(), Some("{find_result}"));
    // The node definitions: GoalCheck is a condition with the published argument names.
    let g = s.actions.get("GoalCheck").unwrap();
    assert_eq!(g.kind, bt_builder::actions::DefKind::Condition);
    let args: Vec<(&str, String)> = g
        .args
        .iter()
        .map(|a| (a.name.as_str(), a.role.to_string()))
        .collect();
    assert_eq!(
        args,
        [
            ("what_to_check", "text".to_string()),
            ("where_to_check", "location".to_string())
        ]
    );
    assert_eq!(s.actions.get("PickUp").unwrap().args.len(), 3);
    assert!(s.tree("clear_mug").is_some());
    let errors: Vec<_> = validate(env)
        .into_iter()
        .filter(|f| f.severity == Severity::Error)
        .collect();
    assert!(errors.is_empty(), "{errors:?}");
}

#[test]
fn two_candidates_are_an_error_naming_them() {
    let d = temp_dir("two-json");
    copy_fixture(&d);
    std::fs::copy(
        fixture().join("environment_data_x.json"),
        d.join("environment_data_y.json"),
    )
    .unwrap();
    let e = Scene::load_dir(&d).unwrap_err();
    match &e {
        SceneError::Ambiguous {
            what, candidates, ..
        } => {
            assert_eq!(what, "environment");
            assert_eq!(
                candidates,
                &["environment_data_x.json", "environment_data_y.json"]
            );
        }
        other => panic!("expected an ambiguity, got {other:?}"),
    }
    let text = e.to_string();
    assert!(
        text.contains("environment_data_x.json, environment_data_y.json")
            && text.contains("environment.json"),
        "{text}"
    );
    // environment.json is the environment whatever else is there.
    std::fs::copy(
        fixture().join("environment_data_x.json"),
        d.join("environment.json"),
    )
    .unwrap();
    let f = scene::find_scene_files(&d).unwrap();
    assert!(f.environment.ends_with("environment.json"));
    Scene::load_dir(&d).unwrap();

    let d = temp_dir("two-json5");
    copy_fixture(&d);
    std::fs::write(d.join("other_nodes.json5"), "{\"Actions\": []}").unwrap();
    let e = Scene::load_dir(&d).unwrap_err();
    assert!(
        matches!(&e, SceneError::Ambiguous { what, candidates, .. }
            if what == "node definitions"
                && candidates == &["node_definitions_x.json5", "other_nodes.json5"]),
        "{e:?}"
    );
    assert!(e.to_string().contains("actions.json5"), "{e}");
}

#[test]
fn experiment_json_and_hidden_files_are_never_the_environment() {
    let d = temp_dir("experiment");
    copy_fixture(&d);
    std::fs::write(d.join("experiment.json"), "{\"criteria\": []}").unwrap();
    std::fs::write(d.join(".environment_data_x.json.tmp"), "{").unwrap();
    std::fs::write(d.join(".backup.json"), "{}").unwrap();
    let f = scene::find_scene_files(&d).unwrap();
    assert!(f.environment.ends_with("environment_data_x.json"));
    // No environment at all: an I/O error that names environment.json and says why.
    let d = temp_dir("no-environment");
    std::fs::copy(
        fixture().join("node_definitions_x.json5"),
        d.join("node_definitions_x.json5"),
    )
    .unwrap();
    let e = Scene::load_dir(&d).unwrap_err();
    assert!(matches!(e, SceneError::Io { .. }), "{e:?}");
    assert!(
        e.to_string().contains("environment.json") && e.to_string().contains("*.json"),
        "{e}"
    );
    // The pure rule, as the browser applies it to the names of the files opened together.
    let names = ["a.json5", "Env.JSON", "experiment.json", "tree.mdsl"];
    assert_eq!(
        pick_scene_file(&names, SceneFileKind::Environment),
        Ok(Some(1))
    );
    assert_eq!(pick_scene_file(&names, SceneFileKind::Actions), Ok(Some(0)));
    assert_eq!(
        pick_scene_file(&["t.mdsl"], SceneFileKind::Actions),
        Ok(None)
    );
    assert!(scene::looks_like_environment(
        "{\"semantic_map_locations\": {}}"
    ));
    assert!(scene::looks_like_environment("{\"environment\": {}}"));
    assert!(!scene::looks_like_environment(
        "{\"type\": \"root\", \"child\": {}}"
    ));
    assert!(!scene::looks_like_environment("[1]"));
}

#[test]
fn the_derived_world_stands_each_asset_in_front_of_its_location() {
    let env = Scene::load_dir(fixture()).unwrap().environment;
    let sim = derive_simulation(&env);
    let body = |n: &str| sim.asset(n).unwrap_or_else(|| panic!("asset {n}"));
    for (asset, loc) in [
        ("desk", "desk_spot"),
        ("waste_bin", "bin_spot"),
        ("pail_bucket", "pail_spot"),
    ] {
        let l = env.location(loc).unwrap();
        let (p, h) = (l.position.unwrap(), yaw(l.orientation.unwrap()));
        let b = body(asset);
        let size = b.size.unwrap();
        assert_eq!(size, default_asset_body(asset).size, "{asset}");
        let c = b.position.unwrap();
        let (dx, dy) = (c[0] - p[0], c[1] - p[1]);
        // Ahead of the robot's stand by the stand-off plus half its depth, straight ahead, turned alike.
        let ahead = dx * h.cos() + dy * h.sin();
        let side = -dx * h.sin() + dy * h.cos();
        assert!(
            (ahead - (STAND_OFF + size[0] / 2.0)).abs() < 1e-3,
            "{asset}: {ahead}"
        );
        assert!(side.abs() < 1e-3, "{asset}: {side}");
        assert!((yaw(b.orientation.unwrap()) - h).abs() < 1e-6, "{asset}");
    }
    let kind = |n: &str| body(n).extra.get("kind").and_then(Value::as_str);
    assert_eq!(kind("desk"), None);
    assert_eq!(kind("waste_bin"), Some("container"));
    assert_eq!(kind("pail_bucket"), Some("container"));
    assert_eq!(body("waste_bin").shape, Some(scene::Shape::Cylinder));
    // One mug, on the desk's top, inside its footprint, empty and clean (no hidden properties).
    let names: Vec<&str> = sim.instances.as_ref().unwrap().keys().collect();
    assert_eq!(names, ["mug_1"]);
    let m = sim.instance("mug_1").unwrap();
    assert_eq!(m.type_name.as_deref(), Some("mug"));
    assert_eq!(m.asset.as_deref(), Some("desk"));
    assert_eq!(m.state, Some(scene::ObjectState::OnSomething));
    assert!(m.hidden.is_none());
    let (mp, dp) = (m.body.position.unwrap(), body("desk").position.unwrap());
    assert!((mp[2] - 0.75).abs() < 1e-9, "{mp:?}");
    assert!(
        (mp[0] - dp[0]).abs() < 0.3 && (mp[1] - dp[1]).abs() < 0.5,
        "{mp:?}"
    );
    // Near the robot's side of the desk: the first row is EDGE_MARGIN behind the near edge.
    let near_edge = dp[0] - 0.3;
    assert!(
        (mp[0] - near_edge - scene::EDGE_MARGIN).abs() < 1e-3,
        "{mp:?}"
    );
    // The robot starts at the first location; nothing is open.
    assert_eq!(
        sim.robot_start().unwrap().location.as_deref(),
        Some("desk_spot")
    );
    assert!(sim
        .assets
        .as_ref()
        .unwrap()
        .iter()
        .all(|(_, b)| b.valid().unwrap().open.is_none()));
    // Deterministic, and no layout warnings for this folder.
    assert_eq!(derive_simulation(&env), sim);
    assert!(
        !validate(&env)
            .iter()
            .any(|f| f.message.contains("derived world")),
        "{:?}",
        validate(&env)
    );
}

#[test]
fn the_derived_world_spreads_objects_and_prefers_current_loc() {
    let env = env_of(json!({
        "semantic_map_locations": {
            "a": {"position": [0.0, 0.0, 0.0], "orientation": [0, 0, 0, 1]},
            "current_loc": {"position": [3.0, 3.0, 0.0], "orientation": [0, 0, 0.6, 0.8]}
        },
        "objects_metadata": {"cup": {}, "mug": {}, "glass": {}, "bottle": {}, "plate": {}, "sponge": {}, "can": {}},
        "assets_metadata": ["table", "trash_can", "box", "shelf"],
        "asset_object_relations": {
            "table": ["cup", "(on_something)mug", "glass", "bottle", "plate", "can", "cup"],
            "box": ["(inside_something)sponge"],
            "trash_can": [],
            "shelf": []
        },
        "location_asset_relations": {"a": ["table", "trash_can"], "current_loc": ["box"]}
    }));
    let sim = derive_simulation(&env);
    assert_eq!(
        sim.robot_start().unwrap().location.as_deref(),
        Some("current_loc")
    );
    let insts: Vec<(&str, &scene::Instance)> = sim
        .instances
        .as_ref()
        .unwrap()
        .iter()
        .map(|(k, e)| (k, e.valid().unwrap()))
        .collect();
    // One instance per object name: "cup" is listed twice.
    let names: Vec<&str> = insts.iter().map(|(k, _)| *k).collect();
    assert_eq!(
        names,
        ["cup_1", "mug_1", "glass_1", "bottle_1", "plate_1", "can_1", "sponge_1"]
    );
    let table = sim.asset("table").unwrap();
    let tp = table.position.unwrap();
    let ts = table.size.unwrap();
    let on_table: Vec<&scene::Instance> = insts
        .iter()
        .map(|(_, i)| *i)
        .filter(|i| i.asset.as_deref() == Some("table"))
        .collect();
    assert_eq!(on_table.len(), 6);
    for (k, a) in on_table.iter().enumerate() {
        let p = a.body.position.unwrap();
        let r = a.body.size.unwrap()[0].max(a.body.size.unwrap()[1]) / 2.0;
        assert!((p[2] - ts[2]).abs() < 1e-9, "on top");
        assert!(
            (p[0] - tp[0]).abs() + r <= ts[0] / 2.0 + 1e-9
                && (p[1] - tp[1]).abs() + r <= ts[1] / 2.0 + 1e-9,
            "inside the table's footprint: {p:?} on {tp:?} {ts:?}"
        );
        for b in &on_table[k + 1..] {
            let q = b.body.position.unwrap();
            let rb = b.body.size.unwrap()[0].max(b.body.size.unwrap()[1]) / 2.0;
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            assert!(d >= r + rb, "objects overlap: {p:?} {q:?}");
        }
    }
    // Two assets at one location stand side by side without overlapping, the first on the robot's left.
    let bin = sim.asset("trash_can").unwrap().position.unwrap();
    let bs = sim.asset("trash_can").unwrap().size.unwrap();
    assert!(
        tp[1] > bin[1],
        "table left of the trash can: {tp:?} {bin:?}"
    );
    assert!(tp[1] - ts[1] / 2.0 >= bin[1] + bs[1] / 2.0 - 1e-9);
    assert!(tp[0] - ts[0] / 2.0 >= STAND_OFF - 1e-9 && bin[0] - bs[0] / 2.0 >= STAND_OFF - 1e-9);
    // Inside a container: on its bottom, within its walls.
    let sponge = sim.instance("sponge_1").unwrap();
    assert_eq!(sponge.state, Some(scene::ObjectState::InsideSomething));
    let bx = sim.asset("box").unwrap();
    assert_eq!(
        bx.extra.get("kind").and_then(Value::as_str),
        Some("container")
    );
    assert!(sponge.body.position.unwrap()[2] < 0.05);
    // An asset at no location stands apart, beyond everything on the -y side.
    let shelf = sim.asset("shelf").unwrap().position.unwrap();
    assert!(shelf[1] < bin[1] - 1.0, "{shelf:?}");
    // Writing the world out gives a file without findings on its simulation block.
    let mut written = env.clone();
    scene::write_derived_simulation(&mut written).unwrap();
    assert!(!written.derives_world());
    let findings: Vec<_> = validate(&written)
        .into_iter()
        .filter(|f| f.path.starts_with("$.simulation"))
        .collect();
    assert!(findings.is_empty(), "{findings:?}");
    assert!(scene::write_derived_simulation(&mut written).is_err());
}

#[test]
fn overlapping_derived_assets_are_reported() {
    let env = env_of(json!({
        "semantic_map_locations": {
            "a": {"position": [0.0, 0.0, 0.0], "orientation": [0, 0, 0, 1]},
            "b": {"position": [0.1, 0.0, 0.0], "orientation": [0, 0, 0, 1]}
        },
        "assets_metadata": ["table", "desk"],
        "location_asset_relations": {"a": ["table"], "b": ["desk"]}
    }));
    let f = validate(&env);
    assert!(
        f.iter().any(|f| f.severity == Severity::Warning
            && f.path == "$.semantic_map_locations.b"
            && f.message.contains("'table' and 'desk' overlap")),
        "{f:?}"
    );
    // With a simulation block the file's world is used and nothing is derived.
    let mut explicit = env.clone();
    scene::write_derived_simulation(&mut explicit).unwrap();
    assert!(!validate(&explicit)
        .iter()
        .any(|f| f.message.contains("derived world")));
}

fn paper_tree() -> bt_builder::tree::Tree {
    let s = Scene::load_dir(fixture()).unwrap();
    mdsl::parse(&s.tree("clear_mug").unwrap().text).unwrap()
}

#[test]
fn the_derived_world_written_out_is_the_same_world() {
    let s = Scene::load_dir(fixture()).unwrap();
    let mut written = s.environment.clone();
    scene::write_derived_simulation(&mut written).unwrap();
    let again = Environment::from_json_str(&written.to_json_string()).unwrap();
    let tree = paper_tree();
    let a = Setup::with_cafe_bot(s.environment.clone(), s.actions.clone()).unwrap();
    let b = Setup::with_cafe_bot(again, s.actions.clone()).unwrap();
    let (ra, rb) = (
        SimRun::with_truth(&a, &tree, 1).unwrap(),
        SimRun::with_truth(&b, &tree, 1).unwrap(),
    );
    assert_eq!(ra.world().snapshot(), rb.world().snapshot());
    let names: Vec<&str> = ra.world().assets.iter().map(|x| x.name.as_str()).collect();
    assert_eq!(names, ["desk", "waste_bin", "pail_bucket"]);
}

#[test]
fn the_papers_tree_runs_on_a_folder_of_published_files() {
    let s = Scene::load_dir(fixture()).unwrap();
    let setup = Setup::with_cafe_bot(s.environment.clone(), s.actions.clone()).unwrap();
    let mut run = SimRun::with_truth(&setup, &paper_tree(), 1).unwrap();
    let out = run.run_to_end(20_000);
    let events: Vec<String> = run
        .sim_events()
        .iter()
        .map(|e| format!("{} {} {} {}", e.action, e.step, e.what, e.detail))
        .collect();
    assert_eq!(out.root, State::Succeeded, "{}", events.join("\n"));
    // The derived mug is empty: the else branch threw it away without pouring.
    let deeds = run.deeds();
    assert!(deeds.iter().any(|d| d.action == "ThrowAway" && d.succeeded));
    assert!(!deeds.iter().any(|d| d.action == "PourIntoBucket"));
    // GoalCheck at current_loc did not drive anywhere.
    assert!(
        !events
            .iter()
            .any(|e| e.starts_with("GoalCheck") && e.contains("NAVIGATION")),
        "{}",
        events.join("\n")
    );
    let w = run.world();
    let bin = w.asset("waste_bin").unwrap();
    assert!(w.is_inside(w.object_index("mug_1").unwrap(), bin));
}

/// A robot mapping without a robot model, for the argument addressing.
const MAPPING: &str = r#"{
  "robot": "test", "urdf": "none.urdf", "camera_link": "cam",
  "arm": {"tool_link": "tool", "chain_root": "base", "gripper_joint": "g"},
  "head": {"pan_joint": "p", "tilt_joint": "t"},
  "nodes": {
    "GoalCheck": [
      {"step": "NAVIGATION", "to": "@where_to_check_goal"},
      {"step": "LOOK", "at": "@where_to_check_goal"},
      {"step": "CONDITION", "check": "at(@where_to_check_goal)"},
      {"step": "PERCEPTION", "question": "@ultimate_goal"}
    ],
    "Go": [{"step": "NAVIGATION", "to": "@location"}],
    "Wait": [{"step": "WAIT", "seconds": "@2", "note": "@1 then @2"}],
    "Move": [{"step": "NAVIGATION", "to": "@location"}]
  }
}"#;

fn defs(json5: &str) -> ActionSet {
    ActionSet::from_json5(json5).unwrap()
}

fn call(name: &str, args: &[&str]) -> Call {
    Call::new(name, args.iter().map(|a| Arg::Str(a.to_string())).collect())
}

#[test]
fn the_mapping_addresses_arguments_by_name_alias_role_and_position() {
    let map = SkillMap::from_json_str(MAPPING).unwrap();
    let project = defs(
        r#"{"Conditions": [{"Node": "GoalCheck", "@ultimate_goal": "", "@where_to_check_goal": ""}]}"#,
    );
    let published = defs(
        r#"{"Conditions": [{"Node": "GoalCheck", //x
            "@what_to_check": "", "@where_to_check": "",},],}"#,
    );
    let c = call("GoalCheck", &["the mug is in the waste bin", "bin_spot"]);
    for set in [&project, &published] {
        let steps = map.expand(set.get("GoalCheck"), &c).unwrap().unwrap();
        let kinds: Vec<StepKind> = steps.iter().map(|s| s.kind).collect();
        assert_eq!(
            kinds,
            [
                StepKind::Navigation,
                StepKind::Look,
                StepKind::Condition,
                StepKind::Perception
            ]
        );
        assert_eq!(steps[0].text("to"), Some("bin_spot"));
        assert_eq!(steps[2].text("check"), Some("at(bin_spot)"));
        assert_eq!(
            steps[3].text("question"),
            Some("the mug is in the waste bin")
        );
    }
    // current_loc: where the robot is; nothing drives, turns the head or checks the place.
    let here = call("GoalCheck", &["the mug is in the waste bin", "current_loc"]);
    let steps = map
        .expand(published.get("GoalCheck"), &here)
        .unwrap()
        .unwrap();
    assert_eq!(steps.len(), 1);
    assert_eq!(steps[0].kind, StepKind::Perception);
    // By role: the one location argument, whatever its name.
    let go = defs(r#"{"Actions": [{"Node": "Go", "@destination_location": ""}]}"#);
    let steps = map
        .expand(go.get("Go"), &call("Go", &["bin_spot"]))
        .unwrap()
        .unwrap();
    assert_eq!(steps[0].text("to"), Some("bin_spot"));
    // Two location arguments: an error naming them.
    let mv = defs(r#"{"Actions": [{"Node": "Move", "@from_location": "", "@to_location": ""}]}"#);
    let e = map
        .expand(mv.get("Move"), &call("Move", &["a", "b"]))
        .unwrap()
        .unwrap_err();
    assert!(
        e.contains("@from_location, @to_location") && e.contains("@1"),
        "{e}"
    );
    // By position, 1-based, also without a definition; past the end is an error.
    let wait = defs(r#"{"Actions": [{"Node": "Wait", "@what": "", "@seconds": ""}]}"#);
    let w = Call::new("Wait", vec![Arg::Str("breath".into()), Arg::Number(1.5)]);
    for d in [wait.get("Wait"), None] {
        let steps = map.expand(d, &w).unwrap().unwrap();
        assert_eq!(steps[0].number("seconds"), Some(1.5));
        assert_eq!(steps[0].text("note"), Some("breath then 1.5"));
    }
    let one = defs(r#"{"Actions": [{"Node": "Wait", "@what": ""}]}"#);
    let e = map
        .expand(one.get("Wait"), &call("Wait", &["x"]))
        .unwrap()
        .unwrap_err();
    assert!(e.contains("@2") && e.contains("1 argument"), "{e}");
}

#[test]
fn the_shipped_mapping_runs_both_goal_checks() {
    let s = Scene::load_dir(fixture()).unwrap();
    let setup = Setup::with_cafe_bot(s.environment.clone(), s.actions.clone()).unwrap();
    let c = call("GoalCheck", &["the mug is in the waste bin", "bin_spot"]);
    let steps = setup
        .skills
        .expand(s.actions.get("GoalCheck"), &c)
        .unwrap()
        .unwrap();
    assert!(steps
        .iter()
        .any(|st| st.kind == StepKind::Navigation && st.text("to") == Some("bin_spot")));
    assert!(steps.iter().any(|st| st.kind == StepKind::Perception
        && st.text("question") == Some("the mug is in the waste bin")));
}

#[test]
fn check_prompt_and_run_take_a_folder_of_published_files() {
    let tree = "tests/published/trees/clear_mug.mdsl";
    let o = bt(&["check", tree, "--scene", "tests/published"]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    assert!(out(&o).contains("ok"), "{}", out(&o));
    let o = bt(&[
        "prompt",
        "--scene",
        "tests/published",
        "--instruction",
        "throw away the mug on the desk",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    for name in ["desk_spot", "pail_bucket", "PickUp", "throw away the mug"] {
        assert!(text.contains(name), "{name} missing from:\n{text}");
    }
    let o = bt(&[
        "run",
        "--scene",
        "tests/published",
        "--tree",
        tree,
        "--perception",
        "truth",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    assert!(out(&o).contains("succeeded"), "{}", out(&o));
    // Two environment candidates: exit 2 and both names.
    let d = temp_dir("cli-ambiguous");
    copy_fixture(&d);
    std::fs::copy(
        fixture().join("environment_data_x.json"),
        d.join("environment_data_copy.json"),
    )
    .unwrap();
    let o = bt(&["check", tree, "--scene", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", out(&o));
    assert!(
        out(&o).contains("environment_data_copy.json, environment_data_x.json"),
        "{}",
        out(&o)
    );
}

#[test]
fn the_app_opens_the_folder_and_writes_the_derived_world_out() {
    use egui_kittest::kittest::Queryable;
    let mut h = super::support::app::app_with(bt_builder::ui::StartOptions {
        scene: Some(fixture()),
        no_session: true,
        ..Default::default()
    });
    h.run_steps(2);
    assert!(h.state().document().scene.environment.derives_world());
    assert!(
        h.state().run_state().is_some(),
        "the derived world was built: {}",
        h.state().core().status()
    );
    h.get_by_label("Scene").click();
    h.run_steps(2);
    h.get_by_label_contains("Derived world (3 assets, 1 objects)")
        .click();
    h.run_steps(2);
    h.get_by_label_contains("mug_1 (mug): on_something desk");
    h.get_by_label("Write derived world as simulation block")
        .click();
    h.run_steps(2);
    let env = &h.state().document().scene.environment;
    assert!(!env.derives_world(), "the file now has a simulation block");
    assert_eq!(env.instance_names(), ["mug_1"]);
    assert_eq!(
        env.sim().unwrap(),
        &derive_simulation(&Scene::load_dir(fixture()).unwrap().environment)
    );
}

/// The published situation values are for another robot's hand and reach: where IK cannot reach what a
/// value asks for, the run uses the mapping's default for that field and notes it once.
#[test]
fn situation_values_beyond_reach_fall_back_to_the_defaults_with_one_note_each() {
    let dir = temp_dir("beyond-reach");
    copy_fixture(&dir);
    let path = dir.join("environment_data_x.json");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    // Our own numbers, all beyond cafe_bot's arm: a stop 0.9 m before the mug, a pre-grasp pose far
    // to the side and above, a stop 0.85 m before the bin and a drop pose 1 m over it and off to the side.
    let mug = &mut v["objects_metadata"]["mug"]["right situation"];
    mug["nav_position"] = json!([0.9, 0.05, 0.0]);
    mug["bring_position"] = json!([-0.2, -0.35, 0.25]);
    mug["bring_orientation"] = json!([0.0, 0.0, -0.5, 0.8660254]);
    let bin = &mut v["assets_metadata"]["waste_bin"]["default situation"];
    bin["nav_position"] = json!([0.85, 0.2, 0.0]);
    bin["bring_position"] = json!([0.45, -0.3, 1.0]);
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let s = Scene::load_dir(&dir).unwrap();
    let setup = Setup::with_cafe_bot(s.environment.clone(), s.actions.clone()).unwrap();
    let mut run = SimRun::with_truth(&setup, &paper_tree(), 1).unwrap();
    let out = run.run_to_end(20_000);
    let events: Vec<String> = run
        .sim_events()
        .iter()
        .map(|e| format!("{} {} {} {}", e.action, e.step, e.what, e.detail))
        .collect();
    assert_eq!(out.root, State::Succeeded, "{}", events.join("\n"));
    let w = run.world();
    let bin = w.asset("waste_bin").unwrap();
    assert!(w.is_inside(w.object_index("mug_1").unwrap(), bin));
    let notes: Vec<&str> = run.notes().iter().map(|n| n.text.as_str()).collect();
    for (at, field) in [
        ("objects_metadata.mug.\"right situation\"", "nav_position"),
        ("objects_metadata.mug.\"right situation\"", "bring_position"),
        (
            "assets_metadata.waste_bin.\"default situation\"",
            "nav_position",
        ),
        (
            "assets_metadata.waste_bin.\"default situation\"",
            "bring_position",
        ),
    ] {
        let n = notes
            .iter()
            .filter(|n| {
                n.starts_with(&format!("{at}: {field}")) && n.contains("out of this robot's reach")
            })
            .count();
        assert_eq!(n, 1, "one note for {at} {field}: {notes:#?}");
    }
    assert!(notes
        .iter()
        .filter(|n| n.contains("out of this robot's reach"))
        .all(|n| n.contains("the mapping's default is used")));
    // The same run again is the same trace (the fallback is deterministic).
    let mut again = SimRun::with_truth(&setup, &paper_tree(), 1).unwrap();
    again.run_to_end(20_000);
    assert_eq!(run.trace_jsonl(json!({})), again.trace_jsonl(json!({})));
    let _ = std::fs::remove_dir_all(&dir);
}
