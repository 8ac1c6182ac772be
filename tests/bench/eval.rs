//! Evaluation benchmark (`cargo bench --bench eval`): 1,000 trials of the cafe task with ground-truth
//! perception and variations (one to four cups, which hold coffee, positions, stains) through
//! `bt-builder eval`'s runner, on every core, each trial stored as it finishes. The baseline, measured in
//! the same run: the same number of trials of the unvaried scene run directly with `run_trial` on every
//! core (no drawing, no planning, no store). Printed: wall times and their ratio.

use bt_builder::eval::{run_suite, store, EvalOptions, ModelSource, Suite};
use bt_builder::format::mdsl;
use bt_builder::scene::Scene;
use bt_builder::sim::{run_trial, Experiment, GroundTruth, Setup};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

fn main() {
    let root = env!("CARGO_MANIFEST_DIR");
    let n: usize = std::env::var("EVAL_BENCH_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    let cores = std::thread::available_parallelism()
        .map(|c| c.get())
        .unwrap_or(1);

    // Baseline: the unvaried cafe trial, run directly.
    let dir = format!("{root}/scenes/cafe");
    let scene = Scene::load_dir(&dir).expect("cafe scene");
    let tree = mdsl::parse(&scene.tree("clear_cups").expect("tree").text).expect("parses");
    let exp = Experiment::from_json_str(
        &std::fs::read_to_string(format!("{dir}/experiment.json")).expect("criteria"),
    )
    .expect("criteria parse");
    let setup =
        Setup::with_cafe_bot(scene.environment.clone(), scene.actions.clone()).expect("setup");
    let next = AtomicUsize::new(0);
    let ok = AtomicUsize::new(0);
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..cores {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                if k >= n {
                    break;
                }
                let r = run_trial(
                    &setup,
                    &tree,
                    true,
                    &exp,
                    Box::new(GroundTruth),
                    k + 1,
                    k as u64,
                    20_000,
                    false,
                )
                .expect("runs");
                if r.all_met() {
                    ok.fetch_add(1, Ordering::SeqCst);
                }
            });
        }
    });
    let base = start.elapsed().as_secs_f64();

    // The evaluation: a suite of one case with variations, fixed tree, truth perception.
    let out = std::env::temp_dir().join(format!("bt-eval-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).expect("temp");
    let suite_text = format!(
        "name = 'bench'\nseed = 1\nperception = 'truth'\n[variations]\nobject = 'cup'\ncount = [1, 4]\nliquid = 'random'\n\
         positions = 0.03\nstain_strength = [0.1, 1.0]\n[[case]]\nname = 'cafe'\nscene = '{root}/scenes/cafe'\ntrials = {n}\n\
         tree = '{root}/scenes/cafe/trees/clear_cups.mdsl'\ninstruction = 'Throw away all cups on the table.'\n"
    );
    let suite =
        Suite::from_toml_str(&suite_text, std::path::Path::new(root), "bench").expect("suite");
    let start = Instant::now();
    let o = run_suite(
        &suite,
        &EvalOptions::new(&out),
        &ModelSource::None,
        &|_, _| {},
    )
    .expect("eval");
    store::write_outputs(&out, &o.info, &o.records).expect("outputs");
    let eval = start.elapsed().as_secs_f64();
    assert!(o.errors.is_empty(), "{:?}", o.errors);
    let success = o.records.iter().filter(|r| r.success).count();
    // Resume: the same command again finds every trial stored.
    let start = Instant::now();
    let again = run_suite(
        &suite,
        &EvalOptions::new(&out),
        &ModelSource::None,
        &|_, _| {},
    )
    .expect("eval");
    let resume = start.elapsed().as_secs_f64();
    assert_eq!(again.ran, 0);
    let _ = std::fs::remove_dir_all(&out);

    println!("eval benchmark on {cores} core(s), {n} trials of the cafe task, truth perception");
    println!(
        "  baseline (run_trial, unvaried scene): {base:.2} s ({:.0} trials/s), {}/{n} met every criterion",
        n as f64 / base,
        ok.load(Ordering::SeqCst)
    );
    println!(
        "  eval (variations, store, report):     {eval:.2} s ({:.0} trials/s), {success}/{n} met every criterion",
        n as f64 / eval
    );
    println!(
        "  ratio eval / baseline:                {:.2}x",
        eval / base
    );
    println!(
        "  resume with every trial stored:       {resume:.2} s ({:.3}x the baseline)",
        resume / base
    );
}
