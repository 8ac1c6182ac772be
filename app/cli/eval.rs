//! `bt-builder eval SUITE --out DIR`, `eval compare DIR_A DIR_B`, `eval merge DIR... --out DIR`.

use super::{EXIT_FINDINGS, EXIT_OK, EXIT_UNREADABLE};
use crate::eval::{report, run_suite, store, EvalOptions, ModelSource, Suite};
use clap::{Args, Subcommand};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// The options of `bt-builder eval`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct EvalCommand {
    /// `compare` or `merge`; without one, runs SUITE.
    #[command(subcommand)]
    pub action: Option<EvalAction>,
    /// The suite file (TOML), e.g. suites/paper.toml.
    #[arg(required = true)]
    pub suite: Option<PathBuf>,
    /// The run folder: one file per finished trial, results.json, results.csv, report.html.
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Trials per case (overrides the suite).
    #[arg(long)]
    pub trials: Option<usize>,
    /// Perception of every case: vlm, truth, misjudge:P or scripted:FILE (overrides the suite).
    #[arg(long)]
    pub perception: Option<String>,
    /// `openai` (OPENAI_BASE_URL, OPENAI_API_KEY, BT_BUILDER_MODEL), `replay:FILE` (a recording), or
    /// `replay:DIR` (an earlier eval folder: each trial replays its own stored exchanges).
    #[arg(long)]
    pub provider: Option<String>,
    /// Seed of each case's first trial; trial k uses seed + k - 1 (overrides the suite).
    #[arg(long)]
    pub seed: Option<u64>,
    /// A fixed tree for every case instead of planning (a baseline).
    #[arg(long)]
    pub tree: Option<PathBuf>,
    /// Run only shard I of N (0 <= I < N): the trials whose index in the suite is I mod N.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Worker threads; 0 uses every core.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Model calls in flight at once.
    #[arg(long, default_value_t = 4)]
    pub concurrency: usize,
    /// Model calls of the whole run; trials past it are left for a later run of the same command.
    #[arg(long)]
    pub max_model_calls: Option<u64>,
    /// Tokens of the whole run, as the server reports them (`usage`): once the run's calls have used N,
    /// no new model call starts, and the trials not finished are left for a later run of the same command.
    #[arg(long, value_name = "N")]
    pub max_total_tokens: Option<u64>,
    /// Sampling temperature of the plan requests.
    #[arg(long, default_value_t = crate::planner::DEFAULT_TEMPERATURE)]
    pub temperature: f32,
    /// Nucleus sampling (`top_p`) of the plan requests: only the most likely tokens whose probabilities
    /// add up to P are drawn from.
    #[arg(long, default_value_t = crate::planner::DEFAULT_TOP_P)]
    pub top_p: f32,
    /// Tick limit per trial (a tick is 0.1 s of simulated time).
    #[arg(long, default_value_t = 20_000)]
    pub max_ticks: u64,
    /// Simulated-time limit per trial, seconds.
    #[arg(long, default_value_t = 3_600.0)]
    pub max_sim_time: f64,
    /// Visual checks per trial.
    #[arg(long, default_value_t = 200)]
    pub max_checks: u64,
    /// The prompts folder (else BT_BUILDER_PROMPTS, ./prompts, built-in).
    #[arg(long)]
    pub prompts: Option<PathBuf>,
    /// A robot folder (skills.json + URDF) instead of the built-in cafe_bot.
    #[arg(long)]
    pub robot: Option<PathBuf>,
}

/// `eval compare` and `eval merge`.
#[derive(Debug, Subcommand)]
pub enum EvalAction {
    /// Print two runs side by side; differences whose 95% intervals do not overlap are marked.
    ///
    /// Exit status: 0 when no such difference, 1 when there is one, 2 when a folder cannot be read.
    Compare {
        /// The first run folder.
        a: PathBuf,
        /// The second run folder.
        b: PathBuf,
    },
    /// Combine the folders of shards into one run: the same results and report as one run.
    Merge {
        /// The shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged folder.
        #[arg(long)]
        out: PathBuf,
    },
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--shard '{s}': use I/N with 0 <= I < N, e.g. 0/4");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

fn source(spec: Option<&str>) -> Result<ModelSource, String> {
    let env_set = |k: &str| std::env::var(k).is_ok_and(|v| !v.trim().is_empty());
    if spec.is_none() && !env_set("OPENAI_API_KEY") && !env_set("OPENAI_BASE_URL") {
        return Ok(ModelSource::None);
    }
    if let Some(dir) = spec.and_then(|s| s.strip_prefix("replay:")) {
        let p = PathBuf::from(dir);
        if p.is_dir() {
            return Ok(ModelSource::ReplayRun { dir: p });
        }
    }
    let chosen = super::provider::choose(spec, None)?;
    Ok(ModelSource::Provider {
        provider: chosen.provider,
        model: chosen.model,
    })
}

/// Runs `bt-builder eval`; exit 0 when every trial met every criterion, 1 otherwise, 2 when an input
/// cannot be read, a trial could not be run, or the budget left trials undone.
pub fn run(c: EvalCommand) -> i32 {
    match c.action {
        Some(EvalAction::Compare { a, b }) => compare(&a, &b),
        Some(EvalAction::Merge { dirs, out }) => match store::merge(&dirs, &out) {
            Ok((_, recs)) => {
                eprintln!(
                    "merged {} trial(s) from {} folder(s) into {}",
                    recs.len(),
                    dirs.len(),
                    out.display()
                );
                println!("{}", out.join("report.html").display());
                EXIT_OK
            }
            Err(e) => {
                eprintln!("bt-builder eval merge: {e}");
                EXIT_UNREADABLE
            }
        },
        None => run_eval(&c),
    }
}

fn compare(a: &std::path::Path, b: &std::path::Path) -> i32 {
    let load = |d: &std::path::Path| store::load_results(d);
    match (load(a), load(b)) {
        (Ok(x), Ok(y)) => {
            let (na, nb) = (a.display().to_string(), b.display().to_string());
            let (text, differ) = report::compare((&x.0, &x.1), (&y.0, &y.1), (&na, &nb));
            print!("{text}");
            if differ > 0 {
                EXIT_FINDINGS
            } else {
                EXIT_OK
            }
        }
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("bt-builder eval compare: {e}");
            EXIT_UNREADABLE
        }
    }
}

fn run_eval(c: &EvalCommand) -> i32 {
    let fail = |e: String| {
        eprintln!("bt-builder eval: {e}");
        EXIT_UNREADABLE
    };
    let (Some(suite_path), Some(out)) = (&c.suite, &c.out) else {
        return fail("give a suite file and --out DIR".into());
    };
    let suite = match Suite::load(suite_path) {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    let shard = match c.shard.as_deref().map(parse_shard).transpose() {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    if let Some(p) = &c.perception {
        if let Err(e) = crate::eval::suite::check_perception(p) {
            return fail(e);
        }
    }
    if let Err(e) = crate::planner::check_sampling(c.temperature, c.top_p) {
        return fail(e);
    }
    let src = match source(c.provider.as_deref()) {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    let opts = EvalOptions {
        out: out.clone(),
        trials: c.trials,
        perception: c.perception.clone(),
        seed: c.seed,
        tree: c.tree.clone(),
        shard,
        jobs: c.jobs,
        concurrency: c.concurrency.max(1),
        max_model_calls: c.max_model_calls,
        max_total_tokens: c.max_total_tokens,
        temperature: c.temperature,
        top_p: c.top_p,
        max_ticks: c.max_ticks,
        max_sim_time: c.max_sim_time,
        max_checks: c.max_checks,
        prompts: c.prompts.clone(),
        robot: c.robot.clone(),
        stop: None,
    };
    let bar = std::io::stderr().is_terminal();
    let progress = |d: usize, n: usize| {
        if bar {
            let width = 30;
            let filled = d * width / n.max(1);
            eprint!(
                "\r[{}{}] {d}/{n} trials",
                "#".repeat(filled),
                ".".repeat(width - filled)
            );
            let _ = std::io::stderr().flush();
        }
    };
    let outcome = match run_suite(&suite, &opts, &src, &progress) {
        Ok(o) => o,
        Err(e) => return fail(e),
    };
    if bar {
        eprintln!();
    }
    if let Err(e) = store::write_outputs(out, &outcome.info, &outcome.records) {
        return fail(e);
    }
    for e in &outcome.errors {
        eprintln!("{e}");
    }
    if c.max_total_tokens.is_some()
        && outcome.ran > 0
        && outcome
            .records
            .iter()
            .all(|r| r.tokens.is_none() && r.model_calls > 0)
    {
        eprintln!(
            "warning: the model server reported no token usage, so --max-total-tokens bounds nothing"
        );
    }
    let sums = crate::eval::stats::summaries(&outcome.info, &outcome.records);
    println!(
        "suite {} · model {} · {} trial(s) run, {} already done{}",
        suite.name,
        outcome.info.model,
        outcome.ran,
        outcome.skipped,
        if outcome.left > 0 {
            format!(", {} left by the run's budget", outcome.left)
        } else {
            String::new()
        }
    );
    for s in &sums {
        println!("\n{}", s.name);
        for (n, r) in &s.criteria {
            println!("  {n:<32} {}", r.text());
        }
        println!("  {:<32} {}", "All criteria", s.success.text());
    }
    println!("\nreport: {}", out.join("report.html").display());
    if !outcome.errors.is_empty() || outcome.left > 0 {
        EXIT_UNREADABLE
    } else if outcome.records.iter().all(|r| r.success) {
        EXIT_OK
    } else {
        EXIT_FINDINGS
    }
}
