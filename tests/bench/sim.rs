//! Simulator benchmark: simulated seconds per wall-clock second for the cafe scenario on one core, and
//! trials per second on all cores, measured in the same run (`cargo bench --bench sim`).

use bt_builder::format::mdsl;
use bt_builder::scene::Scene;
use bt_builder::sim::{run_trial, Experiment, GroundTruth, Setup};
use std::time::Instant;

fn main() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cafe");
    let scene = Scene::load_dir(dir).expect("cafe scene");
    let tree = mdsl::parse(&scene.tree("clear_cups").expect("tree").text).expect("parses");
    let exp = Experiment::from_json_str(
        &std::fs::read_to_string(format!("{dir}/experiment.json")).unwrap(),
    )
    .unwrap();
    let setup =
        Setup::with_cafe_bot(scene.environment.clone(), scene.actions.clone()).expect("setup");
    let trial = |k: usize| {
        run_trial(
            &setup,
            &tree,
            true,
            &exp,
            Box::new(GroundTruth),
            k,
            k as u64,
            20_000,
            false,
        )
        .expect("runs")
    };
    // Warm up.
    let first = trial(0);
    assert!(
        first.all_met(),
        "the benchmark scenario must succeed: {first:?}"
    );

    // One core: trials back to back.
    let n = 20;
    let start = Instant::now();
    let mut sim_seconds = 0.0;
    for k in 0..n {
        sim_seconds += std::hint::black_box(trial(k)).sim_time;
    }
    let wall = start.elapsed().as_secs_f64();
    let one_core_rate = n as f64 / wall;
    let speed = sim_seconds / wall;

    // All cores: the same trials spread over threads.
    let cores = std::thread::available_parallelism()
        .map(|c| c.get())
        .unwrap_or(1);
    let start = Instant::now();
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..cores {
            s.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if k >= n * cores {
                    break;
                }
                std::hint::black_box(trial(k));
            });
        }
    });
    let all_wall = start.elapsed().as_secs_f64();
    let all_rate = (n * cores) as f64 / all_wall;

    println!(
        "cafe scenario (clear all cups), ground-truth perception, {:.1} simulated s per trial",
        first.sim_time
    );
    println!("one core : {n} trials in {wall:.2} s wall = {one_core_rate:.1} trials/s");
    println!(
        "           {sim_seconds:.0} simulated s / {wall:.2} wall s = {speed:.0}x real time (goal >= 200x: {})",
        if speed >= 200.0 { "PASS" } else { "MISS" }
    );
    println!(
        "all cores: {cores} threads, {} trials in {all_wall:.2} s = {all_rate:.1} trials/s ({:.2}x the one-core rate)",
        n * cores,
        all_rate / one_core_rate
    );
}
