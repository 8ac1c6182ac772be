//! The environment's situation fields drive the simulated robot: which arm grasps, where the base stops,
//! the direction the gripper approaches and leaves in, where it places; unusable values are noted once.

use bt_builder::exec::State;
use bt_builder::format::mdsl;
use bt_builder::scene::{Environment, Scene};
use bt_builder::sim::{
    resolve_situation, Hand, MotionMap, Setup, SimRun, SkillMap, Target, CAFE_BOT_SKILLS,
};
use serde_json::{json, Value};

const PICK: &str = r#"root { action [PickUp, "cup", "table", "table_area"] }"#;

fn cafe_scene() -> Scene {
    Scene::load_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cafe")).unwrap()
}

/// The cafe scene with its environment JSON changed by `edit`.
fn setup_with(edit: impl FnOnce(&mut Value)) -> Setup {
    let scene = cafe_scene();
    let mut v: Value = serde_json::from_str(&scene.environment.to_json_string()).unwrap();
    edit(&mut v);
    let env = Environment::from_json_str(&v.to_string()).unwrap();
    Setup::with_cafe_bot(env, scene.actions).unwrap()
}

/// The cafe scene whose cup has exactly the one situation `situation` (named `name`).
fn cup_situation(name: &str, situation: Value) -> Setup {
    setup_with(|v| {
        v["objects_metadata"]["cup"] = json!({ name: situation });
    })
}

struct Ran {
    root: State,
    lines: Vec<Value>,
    run: SimRun,
}

fn run(setup: &Setup, tree: &str) -> Ran {
    let tree = mdsl::parse(tree).unwrap();
    let mut run = SimRun::with_truth(setup, &tree, 1).unwrap();
    let out = run.run_to_end(20_000);
    let lines = run
        .trace_jsonl(json!({"seed": 1}))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    Ran {
        root: out.root,
        lines,
        run,
    }
}

impl Ran {
    /// The motion facts of the first finished step whose description starts with `step`.
    fn motion(&self, step: &str) -> &Value {
        self.lines
            .iter()
            .find(|l| {
                l["type"] == "sim"
                    && l["what"] == "done"
                    && l["step"].as_str().is_some_and(|s| is_step(s, step))
            })
            .and_then(|l| l.get("motion"))
            .unwrap_or_else(|| panic!("no motion for {step}: {:#?}", self.sim_lines()))
    }

    fn sim_lines(&self) -> Vec<String> {
        self.lines
            .iter()
            .filter(|l| l["type"] == "sim")
            .map(|l| {
                format!(
                    "{} | {} | {} | {}",
                    l["step"], l["what"], l["detail"], l["motion"]
                )
            })
            .collect()
    }

    fn notes(&self) -> Vec<String> {
        self.lines
            .iter()
            .filter(|l| l["type"] == "note")
            .map(|l| l["text"].as_str().unwrap().to_string())
            .collect()
    }
}

/// Whether the step description `s` (`BRING object=cup to=grasp`) is the step `query` names: its kind
/// and every parameter the query lists.
fn is_step(s: &str, query: &str) -> bool {
    let words: Vec<&str> = s.split(' ').collect();
    let mut q = query.split(' ');
    q.next().is_some_and(|k| words[0] == k) && q.all(|t| words.contains(&t))
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap_or_else(|| panic!("not a vector: {v}"));
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

fn unit(d: [f64; 3]) -> [f64; 3] {
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    [d[0] / n, d[1] / n, d[2] / n]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[test]
fn hand_laterality_left_grasps_with_the_left_arm() {
    for (hand, tool) in [("right", "right_tool_link"), ("left", "left_tool_link")] {
        let setup = cup_situation("right situation", json!({"hand_laterality": hand}));
        let r = run(&setup, PICK);
        assert_eq!(r.root, State::Succeeded, "{hand}: {:#?}", r.sim_lines());
        for step in ["BRING to=pre_grasp", "BRING to=grasp", "GRASP", "PICK"] {
            assert_eq!(r.motion(step)["arm"], hand, "{step}");
        }
        let w = r.run.world();
        assert_eq!(w.robot.model.links[w.tool_link].name, tool);
        // The cup really is in that hand: it sits at the tool's grip, and the other gripper never closed.
        let held = w.held.expect("holding the cup");
        let grip = (w.object_center(held.object) - w.tool_pose().translation.vector)
            .coords
            .norm();
        assert!(
            grip < 0.06,
            "{hand}: the cup is {grip} m from the {hand} tool"
        );
        let other = if hand == "left" { "right" } else { "left" };
        let g = w
            .robot
            .model
            .joint(&format!("{other}_gripper_joint"))
            .unwrap();
        assert_eq!(w.robot.q[g], 0.0, "the {other} gripper stayed as it was");
    }
}

#[test]
fn a_left_situation_alone_grasps_with_the_left_arm_and_a_default_situation_with_the_default() {
    let setup = cup_situation("left situation", json!({"grasp_type": "power"}));
    let r = run(&setup, PICK);
    assert_eq!(r.root, State::Succeeded, "{:#?}", r.sim_lines());
    assert_eq!(r.motion("BRING to=grasp")["arm"], "left");
    assert_eq!(
        r.motion("BRING to=grasp")["situation"],
        "objects_metadata.cup.\"left situation\""
    );
    let setup = cup_situation("default situation", json!({}));
    let r = run(&setup, PICK);
    assert_eq!(r.motion("BRING to=grasp")["arm"], "right");
}

#[test]
fn nav_position_is_where_the_base_stops_and_null_keeps_the_location() {
    // null: the base stays where NAVIGATION to table_area put it.
    let setup = cup_situation("right situation", json!({"nav_position": null}));
    let r = run(&setup, PICK);
    assert_eq!(r.root, State::Succeeded);
    let at_location = vec3(&r.motion("NAVIGATION to=table_area")["base"]);
    assert!(
        (at_location[0] - 0.2).abs() < 1e-6 && (at_location[1] - 0.2).abs() < 1e-6,
        "{at_location:?}"
    );
    assert!(
        r.lines
            .iter()
            .any(|l| l["what"] == "stays" && l["step"] == "NAVIGATION near=cup"),
        "{:#?}",
        r.sim_lines()
    );
    let cup_found = |r: &Ran| -> String {
        r.lines
            .iter()
            .find(|l| l["what"] == "found")
            .map(|l| l["detail"].as_str().unwrap().to_string())
            .unwrap()
    };
    let cup = cup_found(&r);
    let start = cafe_scene();
    let sim: Value = serde_json::from_str(&start.environment.to_json_string()).unwrap();
    let pos = vec3(&sim["simulation"]["instances"][&cup]["position"]);
    // The cup's centre is half its height above its base; the base stops in the plane.
    for n in [[0.5, 0.0, 0.0], [0.45, 0.15, 0.0]] {
        let setup = cup_situation("right situation", json!({"nav_position": n}));
        let r = run(&setup, PICK);
        assert_eq!(r.root, State::Succeeded, "{n:?}: {:#?}", r.sim_lines());
        assert_eq!(
            cup_found(&r),
            cup,
            "FIND sees the same cup from the location"
        );
        let b = vec3(&r.motion("NAVIGATION near=cup")["base"]);
        // Where the cup stands in the base frame at the stop.
        let (dx, dy) = (pos[0] - b[0], pos[1] - b[1]);
        let (c, s) = (b[2].cos(), b[2].sin());
        let local = [c * dx + s * dy, -s * dx + c * dy];
        assert!(
            (local[0] - n[0]).abs() < 0.01 && (local[1] - n[1]).abs() < 0.01,
            "{n:?}: the cup stands at {local:?} in the base frame"
        );
        assert!(
            (b[2] - at_location[2]).abs() < 1e-6,
            "the base keeps the location's heading"
        );
    }
}

#[test]
fn approach_direction_is_the_direction_the_gripper_moves_in_to_the_grasp() {
    let mut measured = Vec::new();
    for a in [[1.0, 0.0, 0.0], [0.5, -0.5, 0.0], [0.7, 0.0, -0.7]] {
        let setup = cup_situation("right situation", json!({"approach_direction": a}));
        let r = run(&setup, PICK);
        assert_eq!(r.root, State::Succeeded, "{a:?}: {:#?}", r.sim_lines());
        let m = r.motion("BRING to=grasp");
        let got = vec3(&m["approach"]);
        let asked = vec3(&m["approach_requested"]);
        assert!(dot(asked, unit(a)) > 0.999, "{a:?} asked {asked:?}");
        assert!(
            dot(got, unit(a)) > 0.97,
            "{a:?}: the gripper moved along {got:?}"
        );
        measured.push(got);
    }
    assert!(
        dot(measured[0], measured[1]) < 0.8,
        "different directions give different motions: {measured:?}"
    );
    // Without one, the gripper approaches horizontally from the base towards the cup.
    let setup = cup_situation("right situation", json!({}));
    let r = run(&setup, PICK);
    let got = vec3(&r.motion("BRING to=grasp")["approach"]);
    assert!(got[2].abs() < 0.1 && got[0] > 0.9, "{got:?}");
}

#[test]
fn depart_direction_is_the_direction_the_object_leaves_in() {
    for d in [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.3]] {
        let setup = cup_situation("right situation", json!({"depart_direction": d}));
        let r = run(&setup, PICK);
        assert_eq!(r.root, State::Succeeded, "{d:?}: {:#?}", r.sim_lines());
        let got = vec3(&r.motion("PICK")["depart"]);
        assert!(
            dot(got, unit(d)) > 0.97,
            "{d:?}: the hand left along {got:?}"
        );
    }
    // No depart direction on the cup: the table's detach direction applies.
    let setup = setup_with(|v| {
        v["objects_metadata"]["cup"] = json!({"right situation": {}});
        v["assets_metadata"] = json!({"table": {"default situation": {"detach_direction": [-0.5, 0.0, 0.5]}},
                                      "trash_can": {}, "bucket": {}});
    });
    let r = run(&setup, PICK);
    assert_eq!(r.root, State::Succeeded, "{:#?}", r.sim_lines());
    let got = vec3(&r.motion("PICK")["depart"]);
    assert!(dot(got, unit([-0.5, 0.0, 0.5])) > 0.97, "{got:?}");
}

#[test]
fn attach_direction_shapes_the_final_motion_of_placing() {
    // The coffee scene has Place: the cup from the counter onto the table.
    let place = r#"root { sequence {
        action [PickUp, "cup", "counter", "counter_area"]
        action [GoTo, "table_area"]
        action [Place, "cup", "table", "table_area"] } }"#;
    let mut got_all = Vec::new();
    for a in [[0.0, 0.0, -1.0], [0.6, 0.0, -0.8]] {
        let scene = Scene::load_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/coffee")).unwrap();
        let mut v: Value = serde_json::from_str(&scene.environment.to_json_string()).unwrap();
        v["assets_metadata"] = json!({"counter": {}, "coffee_machine": {},
                                      "table": {"default situation": {"attach_direction": a}}});
        let env = Environment::from_json_str(&v.to_string()).unwrap();
        let setup = Setup::with_cafe_bot(env, scene.actions).unwrap();
        let r = run(&setup, place);
        assert_eq!(r.root, State::Succeeded, "{a:?}: {:#?}", r.sim_lines());
        let got = vec3(&r.motion("BRING to=place")["attach"]);
        assert!(dot(got, unit(a)) > 0.97, "{a:?}: placed along {got:?}");
        got_all.push(got);
    }
    assert!(dot(got_all[0], got_all[1]) < 0.9, "{got_all:?}");
}

#[test]
fn todo_values_and_unknown_members_are_noted_once_and_defaults_apply() {
    let setup = setup_with(|v| {
        v["objects_metadata"]["cup"] = json!({"right situation": {
            "approach_direction": "TODO", "nav_position": null, "pour_frame": "todo",
            "TODO": "orientation should depend on the cup", "grasp_type": "tripod"}});
        v["assets_metadata"] = json!({
            "table": {},
            "trash_can": {"default situation": {"bring_frame": "{find_result}", "bring_position": "TODO"}},
            "bucket": {"right situation": {"pour_axis_direction": "todo"}}
        });
    });
    let tree = cafe_scene().tree("clear_cups").unwrap().text.clone();
    let r = run(&setup, &tree);
    assert_eq!(r.root, State::Succeeded, "{:#?}", r.sim_lines());
    let notes = r.notes();
    for (what, expect) in [
        ("approach_direction = \"TODO\"", "cup"),
        ("pour_frame = \"todo\"", "cup"),
        ("TODO = ", "cup"),
        ("grasp_type \"tripod\"", "cup"),
        ("bring_position = \"TODO\"", "trash_can"),
        ("pour_axis_direction", "bucket"),
    ] {
        let hits: Vec<&String> = notes.iter().filter(|n| n.contains(what)).collect();
        assert_eq!(hits.len(), 1, "{what}: once per run, in {notes:#?}");
        assert!(hits[0].contains(expect), "{}", hits[0]);
    }
    // Two cups were picked up, the default approach and grasp type applied.
    let grasps: Vec<&Value> = r
        .lines
        .iter()
        .filter(|l| l["what"] == "done" && l["step"] == "BRING object=cup to=grasp")
        .collect();
    assert!(grasps.len() >= 2);
    for g in grasps {
        assert_eq!(g["motion"]["grasp_type"], "power");
        let a = vec3(&g["motion"]["approach_requested"]);
        assert!(a[2].abs() < 1e-9 && a[0] > 0.9, "{a:?}");
    }
}

#[test]
fn find_result_without_a_find_is_noted_and_not_used() {
    let env = setup_with(|v| {
        v["assets_metadata"] = json!({
            "table": {"default situation": {"bring_frame": "{find_result}", "bring_position": [0.0, 0.0, 0.2]}},
            "trash_can": {}, "bucket": {}
        });
    });
    let motion = MotionMap::from_json_str(
        CAFE_BOT_SKILLS,
        &SkillMap::from_json_str(CAFE_BOT_SKILLS).unwrap(),
    )
    .unwrap();
    let r = resolve_situation(
        &env.env,
        Target::Asset("table"),
        Some(Hand::Right),
        false,
        &motion,
    );
    assert!(r.bring.is_none());
    assert!(
        r.notes.iter().any(|n| n.contains("{find_result}")),
        "{:?}",
        r.notes
    );
    let r = resolve_situation(
        &env.env,
        Target::Asset("table"),
        Some(Hand::Right),
        true,
        &motion,
    );
    assert!(r.bring.is_some() && r.notes.is_empty(), "{r:?}");
}

#[test]
fn the_situation_named_after_the_hand_applies_then_default_then_the_first() {
    let setup = setup_with(|v| {
        v["objects_metadata"]["cup"] = json!({
            "left situation": {"approach_direction": [0.0, -1.0, 0.0]},
            "default situation": {"approach_direction": [1.0, 0.0, 0.0]},
            "right situation": {"approach_direction": [0.0, 1.0, 0.0]}
        });
        v["objects_metadata"]["plate"] = json!({
            "left situation": {"approach_direction": [0.0, -1.0, 0.0]},
            "default situation": {"approach_direction": [1.0, 0.0, 0.0]}
        });
        v["objects_metadata"]["fork"] = json!({"situation A": {"grasp_type": "pinch"}});
    });
    let m = &setup.motion;
    let env = &setup.env;
    let r = resolve_situation(env, Target::Object("cup"), None, true, m);
    assert_eq!((r.hand, r.approach), (Hand::Right, Some([0.0, 1.0, 0.0])));
    let r = resolve_situation(env, Target::Object("cup"), Some(Hand::Left), true, m);
    assert_eq!((r.hand, r.approach), (Hand::Left, Some([0.0, -1.0, 0.0])));
    let r = resolve_situation(env, Target::Object("plate"), Some(Hand::Right), true, m);
    assert_eq!(r.approach, Some([1.0, 0.0, 0.0]));
    assert_eq!(
        r.source.as_deref(),
        Some("objects_metadata.plate.\"default situation\"")
    );
    let r = resolve_situation(env, Target::Object("fork"), None, true, m);
    assert_eq!((r.hand, r.grasp_type.as_str()), (Hand::Right, "pinch"));
    // Nothing known: the mapping's defaults, no notes.
    let r = resolve_situation(env, Target::Object("spoon"), None, false, m);
    assert_eq!(r.source, None);
    assert_eq!(
        (r.hand, r.approach, r.nav_position),
        (Hand::Right, None, None)
    );
    assert!(r.notes.is_empty());
}

#[test]
fn the_mapping_defaults_are_read_and_bad_ones_refused_with_their_path() {
    let skills = SkillMap::from_json_str(CAFE_BOT_SKILLS).unwrap();
    let m = MotionMap::from_json_str(CAFE_BOT_SKILLS, &skills).unwrap();
    assert_eq!(m.defaults.hand, Hand::Right);
    assert_eq!(m.arms.len(), 2, "cafe_bot maps both arms");
    assert_eq!(m.arms[&Hand::Left].tool_link, "left_tool_link");
    let mut v: Value = serde_json::from_str(CAFE_BOT_SKILLS).unwrap();
    for (key, bad, path) in [
        (
            "hand_laterality",
            json!("middle"),
            "$.situation_defaults.hand_laterality",
        ),
        (
            "depart_direction",
            json!([0, 0, 0]),
            "$.situation_defaults.depart_direction",
        ),
        (
            "approach_distance",
            json!(-1),
            "$.situation_defaults.approach_distance",
        ),
        (
            "grasp_type",
            json!("tripod"),
            "$.situation_defaults.grasp_type",
        ),
    ] {
        let mut w = v.clone();
        w["situation_defaults"][key] = bad;
        let e = MotionMap::from_json_str(&w.to_string(), &skills).unwrap_err();
        assert!(e.starts_with(path), "{e}");
    }
    // A skills file without arms or defaults still works: one arm, built-in defaults.
    v.as_object_mut().unwrap().remove("arms");
    v.as_object_mut().unwrap().remove("situation_defaults");
    let m = MotionMap::from_json_str(&v.to_string(), &skills).unwrap();
    assert_eq!(m.arms.len(), 1);
    assert_eq!(m.defaults.approach_distance, 0.12);
}

#[test]
fn runs_with_situations_stay_deterministic() {
    let setup = cup_situation(
        "right situation",
        json!({"hand_laterality": "left", "nav_position": [0.5, 0.05, 0.0],
               "approach_direction": [0.6, -0.4, 0.0], "depart_direction": [0, 0, 1]}),
    );
    let tree = cafe_scene().tree("clear_cups").unwrap().text.clone();
    let trace = || {
        let t = mdsl::parse(&tree).unwrap();
        let mut run = SimRun::with_truth(&setup, &t, 5).unwrap();
        let out = run.run_to_end(20_000);
        (out.root, run.trace_jsonl(json!({"seed": 5})))
    };
    let (root, a) = trace();
    let (_, b) = trace();
    assert_eq!(root, State::Succeeded);
    assert_eq!(a, b);
    assert!(a.contains("\"arm\":\"left\""));
}

/// The scene editor's raw JSON, applied in the app, rebuilds the world the viewport runs: the run built
/// from it grasps with the arm, stops where, and approaches in the direction the edit names.
#[test]
fn an_edit_applied_in_the_app_changes_the_motion_the_viewport_run_makes() {
    use crate::support::app::{app_with, no_session};
    use egui_kittest::kittest::Queryable;
    let mut h = app_with(no_session());
    h.run_steps(2);
    h.get_by_label("Scene").click();
    h.run_steps(2);
    // (arm, where the base stopped, the approach) of a PickUp in the world the app's run was built in.
    let facts = |setup: &Setup| {
        let r = run(setup, PICK);
        assert_eq!(r.root, State::Succeeded, "{:#?}", r.sim_lines());
        let grasp = r.motion("BRING to=grasp");
        (
            grasp["arm"].as_str().unwrap().to_string(),
            vec3(&r.motion("NAVIGATION near=cup")["base"]),
            vec3(&grasp["approach"]),
        )
    };
    let (arm, base, approach) = facts(h.state().run_state().unwrap().run.setup());
    assert_eq!(arm, "right");
    let mut v: Value =
        serde_json::from_str(&h.state().document().scene.environment.to_json_string()).unwrap();
    // The left hand, approaching from the left of the cup (the scene's approach, [0.1, 0.5, 0], comes
    // from the right: a left arm cannot reach round to there, and the run says so), from closer in.
    let s = &mut v["objects_metadata"]["cup"]["right situation"];
    s["hand_laterality"] = json!("left");
    s["approach_direction"] = json!([0.1, -0.5, 0.0]);
    s["nav_position"] = json!([0.42, 0.12, 0.0]);
    *h.state_mut().scene_json_mut() = serde_json::to_string_pretty(&v).unwrap();
    h.run_steps(1);
    h.get_by_label("Apply").click();
    h.run_steps(2);
    assert_eq!(h.state().core().scene_error(), None);
    let (arm2, base2, approach2) = facts(h.state().run_state().unwrap().run.setup());
    assert_eq!(arm2, "left");
    assert!(
        (base2[0] - base[0]).abs() + (base2[1] - base[1]).abs() > 0.05,
        "{base:?} -> {base2:?}"
    );
    assert!(
        approach[1] > 0.8 && approach2[1] < -0.8,
        "{approach:?} -> {approach2:?}"
    );
}

/// The cafe scene with its one cup `cup_1` at `(x, y)` on the table (`cup_2` removed).
fn one_cup_at(x: f64, y: f64) -> Setup {
    setup_with(|v| {
        let inst = &mut v["simulation"]["instances"];
        inst.as_object_mut().unwrap().remove("cup_2");
        inst["cup_1"]["position"] = json!([x, y, 0.75]);
    })
}

#[test]
fn a_cup_out_of_reach_from_the_stand_makes_the_base_step_closer_and_one_beyond_stays_out_of_reach()
{
    // As authored the cups are within reach from table_area: the base stays.
    let r = run(&one_cup_at(0.7, 0.08), PICK);
    assert_eq!(r.root, State::Succeeded);
    assert!(r
        .lines
        .iter()
        .any(|l| l["what"] == "stays" && l["step"] == "NAVIGATION near=cup"));
    // Far to the robot's left (its right arm grasps from the right) and far back on the table: out of
    // the arm's reach from table_area (0.2, 0.2). The base steps sideways / closer, keeping its heading
    // and its distance from the table, and the grasp succeeds.
    for (x, y) in [(0.75, 0.43), (0.82, 0.3), (0.8, 0.6)] {
        let r = run(&one_cup_at(x, y), PICK);
        assert_eq!(
            r.root,
            State::Succeeded,
            "cup at ({x}, {y}): {:#?}",
            r.sim_lines()
        );
        let moved = r
            .lines
            .iter()
            .find(|l| l["what"] == "steps closer")
            .unwrap_or_else(|| panic!("cup at ({x}, {y}): no step closer"));
        assert!(
            moved["detail"]
                .as_str()
                .unwrap()
                .contains("cup_1 is out of the arm's reach from here"),
            "{moved}"
        );
        let base = vec3(&r.motion("NAVIGATION near=cup")["base"]);
        let d = ((base[0] - 0.2).powi(2) + (base[1] - 0.2).powi(2)).sqrt();
        assert!(
            d > 0.01 && d <= 0.4 + 1e-9,
            "cup at ({x}, {y}): base {base:?}"
        );
        assert!(
            (base[2] - -0.07995737744402315).abs() < 1e-6,
            "the heading is kept: {base:?}"
        );
        // The base (radius 0.28) stays clear of the table (near edge at x = 0.55).
        assert!(base[0] + 0.28 <= 0.55 - 0.02 + 1e-6, "{base:?}");
        assert!(r.run.world().held.is_some(), "cup at ({x}, {y}) is held");
    }
    // At the far edge of the table no stop in range reaches it: the base stays and the grasp fails
    // honestly, saying how far short the hand stops.
    let r = run(&one_cup_at(1.1, 0.2), PICK);
    assert_eq!(r.root, State::Failed);
    assert!(r
        .lines
        .iter()
        .any(|l| l["what"] == "stays" && l["step"] == "NAVIGATION near=cup"));
    assert!(
        r.lines.iter().any(|l| l["what"] == "failed"
            && l["detail"]
                .as_str()
                .is_some_and(|d| d.starts_with("target out of reach: the hand stops"))),
        "{:#?}",
        r.sim_lines()
    );
}

#[test]
fn pickup_lifts_the_cup_straight_up_after_the_situations_depart_motion() {
    // The cafe cup's depart direction [-0.1, 0, 0] slides it back along the table; the mapping's second
    // PICK (`"direction": [0, 0, 1]`) then lifts it clear of the cups around it.
    let setup = Setup::with_cafe_bot(cafe_scene().environment, cafe_scene().actions).unwrap();
    let r = run(&setup, PICK);
    assert_eq!(r.root, State::Succeeded);
    let departs: Vec<[f64; 3]> = r
        .lines
        .iter()
        .filter(|l| l["type"] == "sim" && is_step(l["step"].as_str().unwrap_or(""), "PICK"))
        .filter(|l| l["what"] == "done")
        .map(|l| vec3(&l["motion"]["depart"]))
        .collect();
    assert_eq!(departs.len(), 2, "{:#?}", r.sim_lines());
    assert!(
        dot(unit(departs[0]), [-1.0, 0.0, 0.0]) > 0.95,
        "{departs:?}"
    );
    assert!(dot(unit(departs[1]), [0.0, 0.0, 1.0]) > 0.95, "{departs:?}");
}
