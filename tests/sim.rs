//! The simulated cafe robot executing the shipped trees.

use bt_builder::exec::State;
use bt_builder::format::mdsl;
use bt_builder::scene::Scene;
use bt_builder::sim::{Setup, SimRun};

fn cafe() -> (Setup, bt_builder::tree::Tree) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cafe");
    let scene = Scene::load_dir(dir).unwrap();
    let tree = mdsl::parse(&scene.tree("clear_cups").unwrap().text).unwrap();
    (
        Setup::with_cafe_bot(scene.environment, scene.actions).unwrap(),
        tree,
    )
}

#[test]
fn cafe_tree_clears_the_table_with_ground_truth() {
    let (setup, tree) = cafe();
    let mut run = SimRun::with_truth(&setup, &tree, 1).unwrap();
    let out = run.run_to_end(20_000);
    if std::env::var("SIM_DEBUG").is_ok() {
        for e in run.sim_events() {
            eprintln!(
                "{:>5} {:7.2} {:<45} {:<40} {:<15} {}",
                e.tick, e.time, e.action, e.step, e.what, e.detail
            );
        }
        for (i, o) in run.world().objects.iter().enumerate() {
            eprintln!(
                "{} at {:?} liquid {}",
                o.name,
                run.world().object_pose(i).translation.vector,
                o.liquid
            );
        }
    }
    assert_eq!(out.root, State::Succeeded, "{out:?}");
}

#[test]
fn same_scene_tree_and_seed_give_the_same_trace_bit_for_bit() {
    let (setup, tree) = cafe();
    let trace = |seed| {
        let perception = Box::new(bt_builder::sim::Misjudging::new(0.5, seed));
        let mut run = SimRun::new(&setup, &tree, perception, seed).unwrap();
        run.run_to_end(20_000);
        run.trace_jsonl(serde_json::json!({"seed": seed}))
    };
    let a = trace(7);
    let b = trace(7);
    assert!(a.lines().count() > 100, "a real trace");
    assert_eq!(a, b, "two runs differ");
    assert!(
        a.contains("\"type\":\"final\""),
        "final poses are part of the trace"
    );
}

#[test]
fn misjudging_a_stained_cup_breaks_branching_only() {
    let (setup, tree) = cafe();
    let exp = bt_builder::sim::Experiment::from_json_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenes/cafe/experiment.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let always = Box::new(bt_builder::sim::Misjudging::new(1.0, 1));
    let r =
        bt_builder::sim::run_trial(&setup, &tree, true, &exp, always, 1, 1, 20_000, false).unwrap();
    assert_eq!(r.met, [true, true, false, true], "{r:?}");
    let never = Box::new(bt_builder::sim::Misjudging::new(0.0, 1));
    let r =
        bt_builder::sim::run_trial(&setup, &tree, true, &exp, never, 1, 1, 20_000, false).unwrap();
    assert_eq!(r.met, [true, true, true, true], "{r:?}");
}

#[test]
fn failures_are_outcomes_with_reasons() {
    let (setup, _) = cafe();
    let cases = [
        // Nothing in hand to throw away.
        ("root { action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"] }", "condition holding(cup) does not hold"),
        // No such object on the bucket.
        ("root { action [PickUp, \"cup\", \"bucket\", \"bucket_area\"] }", "object not found"),
        // Unknown to the robot.
        ("root { action [Dance] }", "has no mapping for 'Dance'"),
        // A second object while the hand is full.
        (
            "root { sequence { action [PickUp, \"cup_1\", \"table\", \"table_area\"] action [PickUp, \"cup_2\", \"table\", \"table_area\"] } }",
            "condition hand_empty does not hold: the hand holds cup_1",
        ),
        // A visual check the ground truth cannot judge.
        ("root { action [VisualCheck, \"the moon is full of cheese\"] }", "cannot judge"),
    ];
    for (text, reason) in cases {
        let tree = mdsl::parse(text).unwrap();
        let mut run = SimRun::with_truth(&setup, &tree, 1).unwrap();
        let out = run.run_to_end(2_000);
        assert_eq!(out.root, State::Failed, "{text}");
        let reasons: Vec<String> = run
            .exec_events()
            .iter()
            .filter_map(|e| e.reason.clone())
            .collect();
        assert!(
            reasons.iter().any(|r| r.contains(reason)),
            "{text}: {reasons:?}"
        );
    }
}

#[test]
fn cups_end_where_physics_puts_them() {
    let (setup, tree) = cafe();
    let mut run = SimRun::with_truth(&setup, &tree, 1).unwrap();
    run.run_to_end(20_000);
    let w = run.world();
    let can = w.asset("trash_can").unwrap();
    for i in 0..w.objects.len() {
        let p = w.object_pose(i).translation.vector;
        assert!(w.is_inside(i, can), "{} at {p:?}", w.objects[i].name);
        assert!(p.z < can.shape.height(), "below the rim");
    }
    // The coffee went into the bucket, not onto the floor.
    assert!(
        w.asset("bucket").unwrap().liquid > 0.19,
        "bucket holds the coffee"
    );
    assert!(w.spilled < 0.01);
}

/// Runs the cafe tree with a deferring evaluator whose answers come from ground truth after `idle` calls
/// of `tick` (the model "thinking"); returns the trace.
fn deferred_trace(idle: usize) -> (String, bt_builder::exec::State, usize) {
    use bt_builder::sim::{Deferred, GroundTruth};
    let (setup, tree) = cafe();
    let mut run = SimRun::new(&setup, &tree, Box::new(Deferred::new("test")), 3).unwrap();
    let mut answered = 0;
    loop {
        let out = run.run_to_end(20_000);
        let Some(p) = run.waiting().cloned() else {
            return (
                run.trace_jsonl(serde_json::json!({"seed": 3})),
                out.root,
                answered,
            );
        };
        assert!(
            !p.scene.primitives.is_empty(),
            "the view is kept with the question"
        );
        let t = run.world().time;
        for _ in 0..idle {
            run.tick();
            assert_eq!(run.world().time, t, "nothing moves while waiting");
        }
        let j = GroundTruth::truth(&p.question, run.world());
        assert!(run.answer(j, None));
        answered += 1;
    }
}

#[test]
fn a_deferred_evaluator_freezes_the_run_so_waiting_never_changes_the_trace() {
    let (a, root, n) = deferred_trace(0);
    let (b, _, m) = deferred_trace(5);
    assert_eq!(root, State::Succeeded);
    assert!(n >= 3, "several visual checks were asked: {n}");
    assert_eq!(n, m);
    assert_eq!(a, b, "the time an answer takes does not change the run");
    assert_eq!(
        a.matches("\"type\":\"vlm\"").count(),
        n,
        "answers are in the trace"
    );
}

#[test]
fn runaway_trees_stop_at_the_limit_that_bounds_them_with_a_reason() {
    use bt_builder::sim::{run_trial_with, Deferred, Experiment, Judgement, Limit, Limits};
    let (setup, _) = cafe();
    let forever = mdsl::parse(
        "root { retry { action [GoalCheck, \"there are no cups on the table\", \"table_area\"] } }",
    )
    .unwrap();
    // A model that never says yes: the model-call limit stops it.
    let mut calls = 0;
    let mut never_yes = |run: &mut SimRun| {
        calls += 1;
        Ok(run.answer(Judgement::No("cups are still there".into()), None))
    };
    // (Generous but finite tick and time limits, so a broken model-call limit fails instead of hanging.)
    let limits = Limits {
        max_ticks: 50_000,
        max_sim_time: 1e9,
        max_model_calls: 4,
    };
    let r = run_trial_with(
        &setup,
        &forever,
        true,
        &Experiment::default_criteria(),
        Box::new(Deferred::new("never")),
        (1, 1),
        &limits,
        false,
        &mut never_yes,
    )
    .unwrap();
    assert_eq!(calls, 4, "exactly the allowed calls were made");
    assert!(
        r.note
            .as_deref()
            .is_some_and(|n| n.contains("model-call limit (4 calls)")),
        "{:?}",
        r.note
    );
    // Simulated time bounds a tree that waits forever.
    let waits = mdsl::parse("root { repeat { wait [1000] } }").unwrap();
    let mut run = SimRun::with_truth(&setup, &waits, 1).unwrap();
    let out = run.run_within(&Limits {
        max_ticks: 1_000_000,
        max_sim_time: 5.0,
        max_model_calls: 1,
    });
    assert_eq!(out.limit, Some(Limit::SimTime(5.0)));
    assert!(out.time >= 5.0 && out.time < 5.2, "{}", out.time);
    assert!(out
        .limit
        .unwrap()
        .to_string()
        .contains("simulated-time limit"));
    // And ticks.
    let mut run = SimRun::with_truth(&setup, &waits, 1).unwrap();
    let out = run.run_within(&Limits::ticks(30));
    assert_eq!((out.limit, out.ticks), (Some(Limit::Ticks(30)), 30));
}

/// The cafe scene with its cups' liquid swapped (when `swap`) and the second cup moved by `dy` along
/// the table (towards the first when negative): the arrangements the variations draw.
fn cafe_arranged(swap: bool, dy: f64) -> (Setup, bt_builder::tree::Tree) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cafe");
    let scene = Scene::load_dir(dir).unwrap();
    let text = std::fs::read_to_string(format!("{dir}/environment.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let inst = &mut v["simulation"]["instances"];
    if swap {
        let a = inst["cup_1"]["hidden"].take();
        let b = inst["cup_2"]["hidden"].take();
        inst["cup_1"]["hidden"] = b;
        inst["cup_2"]["hidden"] = a;
    }
    let y = inst["cup_2"]["position"][1].as_f64().unwrap();
    inst["cup_2"]["position"][1] = serde_json::json!(y + dy);
    let env = bt_builder::scene::Environment::from_json_str(&v.to_string()).unwrap();
    let tree = mdsl::parse(&scene.tree("clear_cups").unwrap().text).unwrap();
    (Setup::with_cafe_bot(env, scene.actions).unwrap(), tree)
}

/// Whichever cup holds the coffee, and wherever the second cup stands along the table, the shipped tree
/// clears both into the trash with ground truth. (The arm used to carry the first cup low and far out,
/// so turning the base towards the trash swept it through the second cup and knocked that to the floor.)
#[test]
fn cafe_tree_clears_both_cups_whichever_holds_the_coffee() {
    for swap in [false, true] {
        for dy in [-0.06, 0.0, 0.06] {
            let (setup, tree) = cafe_arranged(swap, dy);
            let mut run = SimRun::with_truth(&setup, &tree, 1).unwrap();
            let out = run.run_to_end(20_000);
            let events: Vec<String> = run
                .sim_events()
                .iter()
                .map(|e| format!("{} {} {} {}", e.action, e.step, e.what, e.detail))
                .collect();
            assert_eq!(
                out.root,
                State::Succeeded,
                "swap {swap} dy {dy}: {}",
                events.join("\n")
            );
            let w = run.world();
            let bin = w.asset("trash_can").unwrap();
            for cup in ["cup_1", "cup_2"] {
                let i = w.object_index(cup).unwrap();
                assert!(
                    w.is_inside(i, bin),
                    "swap {swap} dy {dy}: {cup} is at {:?}, not in the trash can",
                    w.object_pose(i).translation.vector
                );
            }
        }
    }
}

/// Points spread over link `k`'s visual shapes (a 5 x 5 x 5 grid over each box, the centre of others),
/// in the world.
fn link_points(world: &bt_builder::sim::World, k: usize) -> Vec<nalgebra::Point3<f64>> {
    use bt_builder::robot::Shape;
    let pose = world.robot.link_poses()[k];
    let mut out = Vec::new();
    for v in &world.robot.model.links[k].visuals {
        let at = pose * v.origin;
        match v.shape {
            Shape::Box { size } => {
                for i in 0..5 {
                    for j in 0..5 {
                        for l in 0..5 {
                            let f = |n: i32, s: f64| (n as f64 / 4.0 - 0.5) * s;
                            out.push(
                                at * nalgebra::Point3::new(
                                    f(i, size[0]),
                                    f(j, size[1]),
                                    f(l, size[2]),
                                ),
                            );
                        }
                    }
                }
            }
            _ => out.push(at * nalgebra::Point3::origin()),
        }
    }
    out
}

#[test]
fn the_gripper_holds_each_cup_from_outside_its_fingers_on_the_wall() {
    // At every visual check after a PickUp the closed fingers (the links moved by prismatic joints on the
    // tool's parent link) stand outside the held cup's volume, and touch its wall (within 5 mm).
    let (setup, tree) = cafe();
    let mut run = SimRun::new(
        &setup,
        &tree,
        Box::new(bt_builder::sim::Deferred::new("check")),
        1,
    )
    .unwrap();
    let mut checked = 0;
    for _ in 0..20 {
        run.run_to_end(20_000);
        let Some(p) = run.waiting().cloned() else {
            break;
        };
        let w = run.world();
        if let Some(h) = w.held {
            let model = &w.robot.model;
            let wrist = model
                .joints
                .iter()
                .find(|j| j.child == w.tool_link)
                .map(|j| j.parent)
                .expect("the tool link has a parent");
            let fingers: Vec<usize> = model
                .joints
                .iter()
                .filter(|j| j.parent == wrist && j.kind == bt_builder::robot::JointKind::Prismatic)
                .map(|j| j.child)
                .collect();
            assert_eq!(fingers.len(), 2, "two fingers");
            let cup = w.object_pose(h.object);
            let s = w.objects[h.object].shape.size();
            let (r, height) = (s[0] / 2.0, s[2]);
            for &f in &fingers {
                let pts = link_points(w, f);
                let mut nearest = f64::MAX;
                for q in &pts {
                    let l = cup.inverse() * q;
                    let radial = (l.x * l.x + l.y * l.y).sqrt();
                    let inside = radial < r - 0.001 && l.z > 0.001 && l.z < height - 0.001;
                    assert!(
                        !inside,
                        "{}: finger {} reaches into {} at radius {radial:.4} (cup radius {r}), height {:.3}",
                        p.question.text, model.links[f].name, w.objects[h.object].name, l.z
                    );
                    if l.z > 0.0 && l.z < height {
                        nearest = nearest.min((radial - r).abs());
                    }
                }
                assert!(
                    nearest < 0.005,
                    "finger {} is {nearest:.4} m from the wall of {}",
                    model.links[f].name,
                    w.objects[h.object].name
                );
            }
            checked += 1;
        }
        let j = bt_builder::sim::GroundTruth::truth(&p.question, run.world());
        assert!(run.answer(j, None));
    }
    assert!(checked >= 2, "checked {checked} grasps");
}
