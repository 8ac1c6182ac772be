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
