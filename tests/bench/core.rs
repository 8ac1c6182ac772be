//! `cargo bench --bench core`: this project's MDSL parser and executor against Mistreevous 4.3.1.
//!
//! Generates deterministic MDSL definitions of about 40, 400 and 4,000 nodes (nested sequence, selector,
//! parallel, retry, repeat and flip nodes over action and condition leaves with string arguments, like the
//! cafe trees), then measures in one run:
//! - parse: `format::mdsl::parse` (tokenise + build + validate) here, `validateDefinition` (tokenise + convert
//!   + validate) in Mistreevous;
//! - step: one `Executor::step` here, one `BehaviourTree.step()` in Mistreevous. Every generated tree resolves
//!   in one step and visits every node, so each step resets and traverses the whole tree.
//!
//! Before timing, both sides are checked to do the same work: the root state after a step and the number of
//! action and condition calls per step must match between the two and match what the generator expects.
//! Mistreevous is timed by `tests/bench/mistreevous_bench.js` (node). Exits non-zero when node or the npm
//! package is missing, or when the two sides disagree; a missed speed goal is reported, not fatal.
//!
//! For profiling (`perf record`, callgrind): `BT_BENCH_PROFILE=parse:n4000` (or `step:n400`, ...) only
//! repeats that operation on that tree for a few seconds, without node; `BT_BENCH_PROFILE=dump:n400`
//! prints a definition.

use bt_builder::exec::{Executor, LeafCtx, LeafStatus, Leaves, Options, State};
use bt_builder::format::{line_col, mdsl};
use bt_builder::tree::{Arg, Call};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::{exit, Command};
use std::time::{Duration, Instant};

/// The goals from the issue: (definition, what, minimum ratio mistreevous/ours).
const PARSE_GOAL: (&str, f64) = ("n4000", 50.0);
const STEP_GOAL: (&str, f64) = ("n400", 10.0);

/// Batches per measurement (the median is reported, and the best batch beside it) and the least time one
/// batch should take; both sides batch alike.
const BATCHES: usize = 15;
const BATCH_TIME: Duration = Duration::from_millis(20);

// ---------------------------------------------------------------------------------------------------------
// Definitions

/// A small deterministic generator (SplitMix64), so definitions are the same on every run and machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `lo..=hi`.
    fn range(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next() % (hi - lo + 1) as u64) as usize
    }

    /// True with probability `p`.
    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 > 1.0 - p
    }

    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[self.range(0, items.len() - 1)]
    }
}

const VERBS: &[&str] = &[
    "PickUp",
    "PlaceOn",
    "PourIntoBucket",
    "ThrowAway",
    "MoveTo",
    "Wipe",
    "OpenGripper",
    "GoalCheck",
];
const CHECKS: &[&str] = &["Seen", "Holding", "VisualCheck", "Reachable", "IsEmpty"];
const OBJECTS: &[&str] = &["cup", "bowl", "plate", "sponge", "tray"];
const PLACES: &[&str] = &["table", "counter", "bucket", "trash_can", "shelf"];
const AREAS: &[&str] = &["table_area", "counter_area", "bucket_area", "trash_area"];
const FACTS: &[&str] = &[
    "the cup contains liquid",
    "the cup is empty",
    "there are no cups on the table",
    "the gripper is free",
];

/// One generated definition and what running it must do.
struct Definition {
    name: String,
    mdsl: String,
    /// Nodes written, the root included.
    nodes: usize,
    /// Action and condition leaves (each is called exactly once per step).
    actions: u64,
    conditions: u64,
    /// The root's state after every step.
    root: State,
}

struct Generator {
    rng: Rng,
    out: String,
    nodes: usize,
    actions: u64,
    conditions: u64,
}

impl Generator {
    fn line(&mut self, depth: usize, text: &str) {
        for _ in 0..depth {
            self.out.push_str("    ");
        }
        self.out.push_str(text);
        self.out.push('\n');
    }

    /// Writes a subtree of exactly `budget` nodes that resolves `want` (true: succeeded) in one step and
    /// updates every node in it.
    fn subtree(&mut self, budget: usize, want: bool, depth: usize) {
        assert!(budget >= 1);
        if budget == 1 {
            return self.leaf(want, depth);
        }
        if budget == 2 || self.rng.chance(0.15) {
            return self.decorator(budget, want, depth);
        }
        // A composite with 2..=6 children; about half the children are leaves, the rest share the budget.
        let rem = budget - 1;
        let k = self.rng.range(2, 6.min(rem));
        let mut weights: Vec<u64> = (0..k)
            .map(|_| {
                if self.rng.chance(0.5) {
                    0
                } else {
                    self.rng.range(1, 10) as u64
                }
            })
            .collect();
        let extra = rem - k;
        if extra > 0 && weights.iter().all(|&w| w == 0) {
            let i = self.rng.range(0, k - 1);
            weights[i] = 1;
        }
        let total: u64 = weights.iter().sum();
        let mut sizes: Vec<usize> = weights
            .iter()
            .map(|&w| 1 + (extra as u64 * w).checked_div(total).unwrap_or(0) as usize)
            .collect();
        let heaviest = (0..k).max_by_key(|&i| weights[i]).unwrap_or(0);
        sizes[heaviest] += rem - sizes.iter().sum::<usize>();
        // Which children must succeed so that the composite resolves `want` after updating all of them.
        let roll = self.rng.range(0, 9);
        let (keyword, wants): (&str, Vec<bool>) = if roll < 4 {
            // Sequence: all succeed, or all but the last.
            ("sequence", (0..k).map(|i| want || i + 1 < k).collect())
        } else if roll < 8 {
            // Selector: all fail, or all but the last.
            ("selector", (0..k).map(|i| want && i + 1 == k).collect())
        } else {
            // Parallel: all succeed, or one fails (every child is still updated).
            let bad = self.rng.range(0, k - 1);
            ("parallel", (0..k).map(|i| want || i != bad).collect())
        };
        self.nodes += 1;
        self.line(depth, &format!("{keyword} {{"));
        for (size, w) in sizes.into_iter().zip(wants) {
            self.subtree(size, w, depth + 1);
        }
        self.line(depth, "}");
    }

    /// `flip` (child resolves the opposite), `retry [n]` (only to succeed: a failing child would make it
    /// run again next step) or `repeat [n]` (only to fail, for the same reason).
    fn decorator(&mut self, budget: usize, want: bool, depth: usize) {
        let (head, child_wants) = if self.rng.chance(0.5) {
            ("flip".to_string(), !want)
        } else if want {
            (format!("retry [{}]", self.rng.range(1, 5)), true)
        } else {
            (format!("repeat [{}]", self.rng.range(2, 5)), false)
        };
        self.nodes += 1;
        self.line(depth, &format!("{head} {{"));
        self.subtree(budget - 1, child_wants, depth + 1);
        self.line(depth, "}");
    }

    /// An action (succeeds at once) or a condition (answers its first argument, "yes" or "no").
    fn leaf(&mut self, want: bool, depth: usize) {
        self.nodes += 1;
        let n = self.rng.range(1, 40);
        let text = if want && self.rng.chance(0.7) {
            self.actions += 1;
            let (verb, object, place, area) = (
                self.rng.pick(VERBS),
                self.rng.pick(OBJECTS),
                self.rng.pick(PLACES),
                self.rng.pick(AREAS),
            );
            format!("action [Act{verb}{n}, \"{object}\", \"{place}\", \"{area}\"]")
        } else {
            self.conditions += 1;
            let answer = if want { "yes" } else { "no" };
            let check = self.rng.pick(CHECKS);
            if self.rng.chance(0.5) {
                let fact = self.rng.pick(FACTS);
                format!("condition [Cond{check}{n}, \"{answer}\", \"{fact}\"]")
            } else {
                format!("condition [Cond{check}{n}, \"{answer}\"]")
            }
        };
        self.line(depth, &text);
    }
}

fn definition(target: usize, seed: u64) -> Definition {
    let mut g = Generator {
        rng: Rng(seed),
        out: String::new(),
        nodes: 0,
        actions: 0,
        conditions: 0,
    };
    let _ = writeln!(
        g.out,
        "/* Generated benchmark tree: {target} nodes, seed {seed}. */"
    );
    g.nodes += 1;
    g.line(0, "root {");
    g.subtree(target - 1, true, 1);
    g.line(0, "}");
    assert_eq!(
        g.nodes, target,
        "the generator writes exactly the nodes asked for"
    );
    Definition {
        name: format!("n{target}"),
        mdsl: g.out,
        nodes: g.nodes,
        actions: g.actions,
        conditions: g.conditions,
        root: State::Succeeded,
    }
}

// ---------------------------------------------------------------------------------------------------------
// The Rust side

/// Leaves answering like the JavaScript agent: `Act*` actions succeed at once; a `Cond*` condition answers
/// whether its first argument is "yes". Counts the calls.
#[derive(Default)]
struct BenchLeaves {
    actions: u64,
    conditions: u64,
}

impl Leaves for BenchLeaves {
    fn action(&mut self, _ctx: &LeafCtx, call: &Call) -> Result<LeafStatus, String> {
        self.actions += 1;
        if call.name.starts_with("Act") {
            Ok(LeafStatus::Succeeded)
        } else {
            Err(format!("no action '{}'", call.name))
        }
    }

    fn condition(&mut self, _ctx: &LeafCtx, call: &Call) -> Result<bool, String> {
        self.conditions += 1;
        match call.args.first() {
            Some(Arg::Str(s)) if call.name.starts_with("Cond") => Ok(s == "yes"),
            _ => Err(format!("no condition '{}'", call.name)),
        }
    }

    fn delta_time(&mut self) -> f64 {
        0.0
    }
}

/// Nanoseconds per call, over [`BATCHES`] batches.
#[derive(Clone, Copy)]
struct Timing {
    /// The median batch.
    median: f64,
    /// The fastest batch (least disturbed by whatever else the machine runs).
    best: f64,
    /// Calls per batch.
    iters: u64,
}

/// Times `f`: iterations are scaled up until a batch takes [`BATCH_TIME`], then [`BATCHES`] batches are
/// timed.
fn measure(mut f: impl FnMut()) -> Timing {
    let mut iters: u64 = 1;
    loop {
        let t = Instant::now();
        for _ in 0..iters {
            f();
        }
        let e = t.elapsed();
        if e >= BATCH_TIME {
            break;
        }
        let scale = (BATCH_TIME.as_secs_f64() / e.as_secs_f64().max(1e-9)).clamp(1.5, 10.0);
        iters = ((iters as f64) * scale).ceil() as u64;
    }
    let mut per: Vec<f64> = (0..BATCHES)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..iters {
                f();
            }
            t.elapsed().as_nanos() as f64 / iters as f64
        })
        .collect();
    per.sort_by(f64::total_cmp);
    Timing {
        median: per[BATCHES / 2],
        best: per[0],
        iters,
    }
}

/// The timings of one definition on one side.
struct Timings {
    parse: Timing,
    step: Timing,
}

fn fail(msg: &str) -> ! {
    eprintln!("bench core: {msg}");
    exit(1)
}

fn run_ours(d: &Definition) -> Timings {
    let tree = mdsl::parse(&d.mdsl)
        .unwrap_or_else(|e| fail(&format!("{}: the definition does not parse: {e}", d.name)));
    for id in tree.ids() {
        let span = tree.node(id).span.unwrap_or_default();
        if line_col(&d.mdsl, span.start) != (span.line, span.col) {
            fail(&format!("{}: node {id} has span {span:?}", d.name));
        }
    }
    if tree.len() != d.nodes {
        fail(&format!(
            "{}: parsed {} nodes, the generator wrote {}",
            d.name,
            tree.len(),
            d.nodes
        ));
    }
    let mut exec = Executor::new(&tree, Options::seeded(7))
        .unwrap_or_else(|e| fail(&format!("{}: the executor refuses the tree: {e}", d.name)));
    if exec.instances().len() != d.nodes {
        fail(&format!(
            "{}: {} instances for {} nodes",
            d.name,
            exec.instances().len(),
            d.nodes
        ));
    }
    // Every step must resolve the root as expected and call every leaf exactly once.
    for _ in 0..3 {
        let mut leaves = BenchLeaves::default();
        let r = exec.step(&mut leaves);
        if let Some(e) = r.error {
            fail(&format!("{}: step {} failed: {e}", d.name, r.tick));
        }
        if r.root != d.root || leaves.actions != d.actions || leaves.conditions != d.conditions {
            fail(&format!(
                "{}: step {} ended {} with {} actions and {} conditions called; expected {} with {} and {}",
                d.name, r.tick, r.root, leaves.actions, leaves.conditions, d.root, d.actions, d.conditions
            ));
        }
    }

    let parse = measure(|| {
        let t = mdsl::parse(black_box(d.mdsl.as_str()));
        black_box(t.is_ok());
        drop(black_box(t));
    });
    let mut leaves = BenchLeaves::default();
    let step = measure(|| {
        let r = exec.step(black_box(&mut leaves));
        black_box(&r);
    });
    if exec.root_state() != d.root {
        fail(&format!("{}: the tree ended {}", d.name, exec.root_state()));
    }
    Timings { parse, step }
}

// ---------------------------------------------------------------------------------------------------------
// The Mistreevous side

struct Theirs {
    timings: Timings,
    final_state: String,
    actions: u64,
    conditions: u64,
}

fn mistreevous_version(root: &Path) -> String {
    let pkg = root.join("tests/conformance/node_modules/mistreevous/package.json");
    let Ok(text) = std::fs::read_to_string(&pkg) else {
        eprintln!(
            "bench core: mistreevous is not installed ({} is missing).\n\
             Install it with: cd tests/conformance && npm install --no-audit --no-fund",
            pkg.display()
        );
        exit(2);
    };
    serde_json::from_str::<Value>(&text)
        .ok()
        .and_then(|v| v["version"].as_str().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

fn node_version() -> String {
    match Command::new("node").arg("--version").output() {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_string(),
        Ok(o) => {
            eprintln!("bench core: `node --version` failed: {}", o.status);
            exit(2);
        }
        Err(e) => {
            eprintln!(
                "bench core: node is required to time mistreevous, but it could not be started: {e}"
            );
            exit(2);
        }
    }
}

fn run_theirs(root: &Path, defs: &[Definition]) -> Vec<Theirs> {
    let cases: Vec<Value> = defs
        .iter()
        .map(|d| {
            // The same batching as here: iterations calibrated so a batch takes BATCH_TIME, BATCHES batches.
            json!({
                "name": d.name,
                "mdsl": d.mdsl,
                "batches": BATCHES,
                "batch_ms": BATCH_TIME.as_millis() as u64,
            })
        })
        .collect();
    let file: PathBuf =
        std::env::temp_dir().join(format!("bt_builder_bench_{}.json", std::process::id()));
    std::fs::write(&file, Value::Array(cases).to_string())
        .unwrap_or_else(|e| fail(&format!("writing {}: {e}", file.display())));
    let out = Command::new("node")
        .arg(root.join("tests/bench/mistreevous_bench.js"))
        .arg(&file)
        .output();
    let _ = std::fs::remove_file(&file);
    let out = out.unwrap_or_else(|e| {
        eprintln!("bench core: could not run node: {e}");
        exit(2)
    });
    if !out.status.success() {
        eprintln!(
            "bench core: node mistreevous_bench.js failed ({}):\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        exit(2);
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<Value> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            serde_json::from_str(l)
                .unwrap_or_else(|e| fail(&format!("mistreevous_bench.js printed {l:?}: {e}")))
        })
        .collect();
    defs.iter()
        .map(|d| {
            let v = lines
                .iter()
                .find(|v| v["name"] == d.name.as_str())
                .unwrap_or_else(|| {
                    fail(&format!("mistreevous_bench.js said nothing of {}", d.name))
                });
            let num = |k: &str| {
                v[k].as_f64().unwrap_or_else(|| {
                    fail(&format!(
                        "mistreevous_bench.js: {}: no number '{k}'",
                        d.name
                    ))
                })
            };
            let timing = |what: &str| Timing {
                median: num(&format!("{what}_ns")),
                best: num(&format!("{what}_best_ns")),
                iters: num(&format!("{what}_iters")) as u64,
            };
            Theirs {
                timings: Timings {
                    parse: timing("parse"),
                    step: timing("step"),
                },
                final_state: v["final_state"].as_str().unwrap_or("?").to_string(),
                actions: num("actions") as u64,
                conditions: num("conditions") as u64,
            }
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------------------

fn main() {
    let defs: Vec<Definition> = [(40, 1), (400, 2), (4000, 3)]
        .into_iter()
        .map(|(n, seed)| definition(n, seed))
        .collect();
    if let Ok(what) = std::env::var("BT_BENCH_PROFILE") {
        return profile(&defs, &what);
    }

    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let node = node_version();
    let version = mistreevous_version(&root);

    println!("bt-builder core benchmark: format::mdsl::parse and Executor::step vs mistreevous {version} (node {node})");
    for d in &defs {
        println!(
            "  {:>6}: {} nodes ({} actions, {} conditions, every one called once per step), {} bytes of MDSL",
            d.name,
            d.nodes,
            d.actions,
            d.conditions,
            d.mdsl.len()
        );
    }

    let ours: Vec<Timings> = defs.iter().map(run_ours).collect();
    let theirs = run_theirs(&root, &defs);

    // Both sides must do the same work.
    for (d, t) in defs.iter().zip(&theirs) {
        if State::parse(&t.final_state) != Some(d.root)
            || t.actions != d.actions
            || t.conditions != d.conditions
        {
            fail(&format!(
                "{}: mistreevous ended {} with {} actions and {} conditions per step; ours ended {} with {} and {}",
                d.name, t.final_state, t.actions, t.conditions, d.root, d.actions, d.conditions
            ));
        }
    }
    println!("  same work checked: per step both resolve the root '{}' and call the same number of actions and conditions", State::Succeeded);
    println!();

    let us = |ns: f64| ns / 1000.0;
    println!(
        "{:>6} {:>6} | {:>12} {:>15} {:>8} | {:>12} {:>15} {:>8}",
        "tree", "nodes", "parse ours", "mistreevous", "ratio", "step ours", "mistreevous", "ratio"
    );
    println!(
        "{:>6} {:>6} | {:>12} {:>15} {:>8} | {:>12} {:>15} {:>8}",
        "", "", "(µs)", "(µs)", "", "(µs)", "(µs)", ""
    );
    println!("{}", "-".repeat(96));
    for ((d, o), t) in defs.iter().zip(&ours).zip(&theirs) {
        let t = &t.timings;
        println!(
            "{:>6} {:>6} | {:>12.2} {:>15.2} {:>7.1}x | {:>12.3} {:>15.3} {:>7.1}x",
            d.name,
            d.nodes,
            us(o.parse.median),
            us(t.parse.median),
            t.parse.median / o.parse.median,
            us(o.step.median),
            us(t.step.median),
            t.step.median / o.step.median,
        );
    }
    println!();
    let iters: Vec<String> = defs
        .iter()
        .zip(ours.iter().zip(&theirs))
        .map(|(d, (o, t))| {
            let t = &t.timings;
            format!(
                "{} parse {}/{} step {}/{}",
                d.name, o.parse.iters, t.parse.iters, o.step.iters, t.step.iters
            )
        })
        .collect();
    println!(
        "Each figure is the median of {BATCHES} batches of at least {} ms; calls per batch (ours/mistreevous): {}",
        BATCH_TIME.as_millis(),
        iters.join(", ")
    );
    println!();

    let at = |name: &str| {
        defs.iter()
            .position(|d| d.name == name)
            .expect("goal names a generated tree")
    };
    let goal = |what: &str, (name, min): (&str, f64), pick: fn(&Timings) -> Timing| {
        let i = at(name);
        let (o, t) = (pick(&ours[i]), pick(&theirs[i].timings));
        let ratio = t.median / o.median;
        let verdict = if ratio >= min { "PASS" } else { "MISS" };
        println!(
            "{verdict}  {what} on {name}: {ratio:.1}x faster than mistreevous (goal: at least {min}x; \
             best batches: {:.1}x)",
            t.best / o.best
        );
    };
    goal("parse", PARSE_GOAL, |t| t.parse);
    goal("step (one tick)", STEP_GOAL, |t| t.step);
}

/// `BT_BENCH_PROFILE=parse:n4000` / `step:n400`: repeats one operation for about five seconds, or
/// exactly `runs` times with `parse:n4000:runs` (for instruction counts under callgrind);
/// `dump:n4000` prints the definition.
fn profile(defs: &[Definition], what: &str) {
    let mut parts = what.split(':');
    let op = parts.next().unwrap_or("parse");
    let name = parts.next().unwrap_or("n4000");
    let runs: Option<u64> = parts.next().and_then(|r| r.parse().ok());
    let d = defs
        .iter()
        .find(|d| d.name == name)
        .unwrap_or_else(|| fail(&format!("BT_BENCH_PROFILE: no tree '{name}'")));
    if op == "dump" {
        return print!("{}", d.mdsl);
    }
    let tree = mdsl::parse(&d.mdsl).unwrap_or_else(|e| fail(&e.to_string()));
    let mut exec =
        Executor::new(&tree, Options::seeded(7)).unwrap_or_else(|e| fail(&e.to_string()));
    let mut leaves = BenchLeaves::default();
    let start = Instant::now();
    let mut n = 0u64;
    let batch = runs.unwrap_or(16).max(1);
    while n == 0 || (runs.is_none() && start.elapsed() < Duration::from_secs(5)) {
        for _ in 0..batch {
            match op {
                "parse" => drop(black_box(mdsl::parse(black_box(d.mdsl.as_str())))),
                "step" => drop(black_box(exec.step(&mut leaves))),
                _ => fail("BT_BENCH_PROFILE: expected parse:<tree> or step:<tree>"),
            }
        }
        n += batch;
    }
    let per = start.elapsed().as_nanos() as f64 / n as f64;
    println!("{op} {name}: {n} runs, {:.3} µs each", per / 1000.0);
}
