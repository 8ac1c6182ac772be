//! The paper's end-to-end experiment: trials of a tree in a scene, each judged on per-scenario criteria
//! read from where physics left things (`scenes/<name>/experiment.json`).
//!
//! The cafe's criteria are the paper's table: generating a valid BT, removing all cups, correct branching,
//! all cups in the trash bin.

use super::run::{Limits, Setup, SimRun};
use super::world::AssetKind;
use super::Perception;
use crate::exec::State;
use crate::scene::JsonPath;
use crate::tree::Tree;
use serde_json::{json, Value};

/// One criterion of an experiment.
#[derive(Debug, Clone, PartialEq)]
pub enum Check {
    /// The tree parsed and verified without errors.
    ValidTree,
    /// The tree's root ended SUCCEEDED.
    TreeSucceeded,
    /// No object of `object` type rests on or in `asset` at the end.
    NoneOn {
        /// Object type or instance.
        object: String,
        /// The asset.
        asset: String,
    },
    /// Every object of `object` type is on (surface) or inside (container) `asset` at the end.
    AllAt {
        /// Object type or instance.
        object: String,
        /// The asset.
        asset: String,
    },
    /// `action` was performed on exactly the objects of `object` type that started with liquid.
    Branching {
        /// The liquid-handling action, e.g. `PourIntoBucket`.
        action: String,
        /// Object type.
        object: String,
    },
    /// Every object of `object` type holds liquid of kind `liquid` at the end.
    Filled {
        /// Object type.
        object: String,
        /// Liquid kind, e.g. `coffee`.
        liquid: String,
    },
    /// `asset` is clean at the end.
    Clean {
        /// The asset.
        asset: String,
    },
    /// `asset` is open (`open` true) or closed at the end.
    Open {
        /// The asset.
        asset: String,
        /// Wanted state.
        open: bool,
    },
}

/// A named criterion, as the results table shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    /// Column title, e.g. `Removing all cups`.
    pub name: String,
    /// What is checked.
    pub check: Check,
}

/// An experiment definition: its criteria.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The criteria in column order.
    pub criteria: Vec<Criterion>,
}

impl Experiment {
    /// The default when a scene has no experiment file: a valid tree that runs to success.
    pub fn default_criteria() -> Experiment {
        Experiment {
            criteria: vec![
                Criterion {
                    name: "Generating a valid BT".into(),
                    check: Check::ValidTree,
                },
                Criterion {
                    name: "Tree succeeded".into(),
                    check: Check::TreeSucceeded,
                },
            ],
        }
    }

    /// Reads `experiment.json`: `{"criteria": [{"name": .., "check": "none_on", "object": .., "asset": ..}, ..]}`.
    pub fn from_json_str(text: &str) -> Result<Experiment, String> {
        let v: Value =
            serde_json::from_str(text).map_err(|e| format!("{}:{}: {e}", e.line(), e.column()))?;
        let root = JsonPath::root();
        let list = v
            .get("criteria")
            .and_then(Value::as_array)
            .ok_or_else(|| format!("{}: expected a 'criteria' list", root))?;
        let mut criteria = Vec::new();
        for (i, c) in list.iter().enumerate() {
            let path = root.key("criteria").index(i);
            let s = |k: &str| -> Result<String, String> {
                c.get(k)
                    .and_then(Value::as_str)
                    .map(str::to_string)
                    .ok_or_else(|| format!("{}: expected a string", path.key(k)))
            };
            let check = match s("check")?.as_str() {
                "valid_tree" => Check::ValidTree,
                "tree_succeeded" => Check::TreeSucceeded,
                "none_on" => Check::NoneOn { object: s("object")?, asset: s("asset")? },
                "all_at" => Check::AllAt { object: s("object")?, asset: s("asset")? },
                "branching" => Check::Branching { action: s("action")?, object: s("object")? },
                "filled" => Check::Filled { object: s("object")?, liquid: s("liquid")? },
                "clean" => Check::Clean { asset: s("asset")? },
                "open" => Check::Open { asset: s("asset")?, open: true },
                "closed" => Check::Open { asset: s("asset")?, open: false },
                other => {
                    return Err(format!(
                        "{}: unknown check '{other}' (valid_tree, tree_succeeded, none_on, all_at, branching, filled, clean, open, closed)",
                        path.key("check")
                    ))
                }
            };
            criteria.push(Criterion {
                name: s("name")?,
                check,
            });
        }
        Ok(Experiment { criteria })
    }
}

/// The result of one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    /// Trial number, from 1.
    pub trial: usize,
    /// The seed it ran with.
    pub seed: u64,
    /// Whether each criterion held, in the experiment's order.
    pub met: Vec<bool>,
    /// The root's final state.
    pub root: State,
    /// Ticks used.
    pub ticks: u64,
    /// Simulated seconds.
    pub sim_time: f64,
    /// Why the run stopped early, if it did (tick limit, a step error).
    pub note: Option<String>,
    /// The run's trace as JSON lines, when asked for.
    pub trace: Option<String>,
    /// The run's notes ([`SimRun::notes`]): situation values it could not use and what it did instead.
    pub notes: Vec<String>,
}

impl TrialResult {
    /// Whether every criterion held.
    pub fn all_met(&self) -> bool {
        self.met.iter().all(|&m| m)
    }

    /// The trial as JSON.
    pub fn to_json(&self, experiment: &Experiment) -> Value {
        let crit: serde_json::Map<String, Value> = experiment
            .criteria
            .iter()
            .zip(&self.met)
            .map(|(c, m)| (c.name.clone(), Value::Bool(*m)))
            .collect();
        json!({"trial": self.trial, "seed": self.seed, "criteria": crit, "root": self.root,
               "ticks": self.ticks, "sim_time": self.sim_time, "note": self.note})
    }
}

/// Runs one trial: builds the world, ticks the tree to the end (or `max_ticks`), judges the criteria.
#[allow(clippy::too_many_arguments)]
pub fn run_trial(
    setup: &Setup,
    tree: &Tree,
    tree_valid: bool,
    experiment: &Experiment,
    perception: Box<dyn Perception>,
    trial: usize,
    seed: u64,
    max_ticks: u64,
    keep_trace: bool,
) -> Result<TrialResult, String> {
    let mut no_answers = |_: &mut SimRun| Ok(false);
    run_trial_with(
        setup,
        tree,
        tree_valid,
        experiment,
        perception,
        (trial, seed),
        &Limits::ticks(max_ticks),
        keep_trace,
        &mut no_answers,
    )
}

/// [`run_trial`] with an answerer for visual checks that wait on an outside evaluator (a VLM): called
/// whenever the run waits; `Ok(true)` when it answered, `Err` stops the trial with that note.
#[allow(clippy::too_many_arguments)]
pub fn run_trial_with(
    setup: &Setup,
    tree: &Tree,
    tree_valid: bool,
    experiment: &Experiment,
    perception: Box<dyn Perception>,
    (trial, seed): (usize, u64),
    limits: &Limits,
    keep_trace: bool,
    answer: &mut dyn FnMut(&mut SimRun) -> Result<bool, String>,
) -> Result<TrialResult, String> {
    run_trial_observed(
        setup,
        tree,
        tree_valid,
        experiment,
        perception,
        (trial, seed),
        limits,
        keep_trace,
        answer,
        &mut |_| {},
    )
}

/// [`run_trial_with`], calling `observe` after every tick (see [`SimRun::run_within_observed`]).
#[allow(clippy::too_many_arguments)]
pub fn run_trial_observed(
    setup: &Setup,
    tree: &Tree,
    tree_valid: bool,
    experiment: &Experiment,
    perception: Box<dyn Perception>,
    (trial, seed): (usize, u64),
    limits: &Limits,
    keep_trace: bool,
    answer: &mut dyn FnMut(&mut SimRun) -> Result<bool, String>,
    observe: &mut dyn FnMut(&SimRun),
) -> Result<TrialResult, String> {
    let mut run = SimRun::new(setup, tree, perception, seed)?;
    let mut stopped = None;
    let out = loop {
        let out = run.run_within_observed(limits, observe);
        if out.limit.is_some() || run.waiting().is_none() {
            break out;
        }
        match answer(&mut run) {
            Ok(true) => {}
            Ok(false) => {
                stopped = Some("a visual check waits for an answer nobody gives".to_string());
                break out;
            }
            Err(e) => {
                stopped = Some(e);
                break out;
            }
        }
    };
    let note = if stopped.is_some() {
        stopped
    } else if let Some(limit) = out.limit {
        Some(limit.to_string())
    } else {
        run.errors().first().cloned()
    };
    let met = experiment
        .criteria
        .iter()
        .map(|c| judge(&c.check, &run, tree_valid, out.root))
        .collect();
    let trace = keep_trace.then(|| run.trace_jsonl(json!({"trial": trial, "seed": seed})));
    Ok(TrialResult {
        trial,
        seed,
        met,
        root: out.root,
        ticks: out.ticks,
        sim_time: out.time,
        note,
        trace,
        notes: run.notes().iter().map(|n| n.text.clone()).collect(),
    })
}

fn judge(check: &Check, run: &SimRun, tree_valid: bool, root: State) -> bool {
    let w = run.world();
    let of_type = |t: &str| -> Vec<usize> {
        (0..w.objects.len())
            .filter(|&i| w.objects[i].type_name == t || w.objects[i].name == t)
            .collect()
    };
    match check {
        Check::ValidTree => tree_valid,
        Check::TreeSucceeded => root == State::Succeeded,
        Check::NoneOn { object, asset } => match w.asset(asset) {
            Some(a) => of_type(object)
                .iter()
                .all(|&i| !w.is_on(i, a) && !w.is_inside(i, a)),
            None => false,
        },
        Check::AllAt { object, asset } => match w.asset(asset) {
            Some(a) => {
                let objs = of_type(object);
                !objs.is_empty()
                    && objs.iter().all(|&i| match a.kind {
                        AssetKind::Container => w.is_inside(i, a),
                        AssetKind::Surface => w.is_on(i, a),
                    })
            }
            None => false,
        },
        Check::Branching { action, object } => {
            let env = &run.setup().env;
            of_type(object).iter().all(|&i| {
                let name = &w.objects[i].name;
                let had_liquid = env
                    .sim()
                    .and_then(|s| s.instance(name))
                    .and_then(|inst| inst.hidden_property("contains_liquid"))
                    .and_then(Value::as_bool)
                    .unwrap_or(false);
                let acted = run
                    .deeds()
                    .iter()
                    .any(|d| &d.action == action && d.object.as_deref() == Some(name.as_str()));
                had_liquid == acted
            })
        }
        Check::Filled { object, liquid } => {
            let objs = of_type(object);
            !objs.is_empty()
                && objs
                    .iter()
                    .all(|&i| w.objects[i].liquid > 1e-4 && &w.objects[i].liquid_kind == liquid)
        }
        Check::Clean { asset } => w.asset(asset).is_some_and(|a| a.dirt < 0.05),
        Check::Open { asset, open } => w.asset(asset).is_some_and(|a| a.open == *open),
    }
}

/// Column totals: for each criterion, how many trials met it.
pub fn totals(experiment: &Experiment, results: &[TrialResult]) -> Vec<usize> {
    (0..experiment.criteria.len())
        .map(|c| {
            results
                .iter()
                .filter(|r| r.met.get(c) == Some(&true))
                .count()
        })
        .collect()
}

/// The results as the paper prints them: one row per trial, totals written k/N.
pub fn table(experiment: &Experiment, results: &[TrialResult]) -> String {
    let mut head = vec!["Trial".to_string()];
    head.extend(experiment.criteria.iter().map(|c| c.name.clone()));
    head.extend([
        "Root".to_string(),
        "Ticks".to_string(),
        "Sim time".to_string(),
    ]);
    let mut rows: Vec<Vec<String>> = Vec::new();
    for r in results {
        let mut row = vec![r.trial.to_string()];
        row.extend(r.met.iter().map(|&m| {
            if m {
                "yes".to_string()
            } else {
                "no".to_string()
            }
        }));
        row.push(r.root.as_str().to_string());
        row.push(r.ticks.to_string());
        row.push(format!("{:.1} s", r.sim_time));
        rows.push(row);
    }
    let n = results.len();
    let mut total = vec!["Total".to_string()];
    total.extend(
        totals(experiment, results)
            .iter()
            .map(|k| format!("{k}/{n}")),
    );
    total.extend([String::new(), String::new(), String::new()]);
    let widths: Vec<usize> = (0..head.len())
        .map(|c| {
            std::iter::once(&head)
                .chain(rows.iter())
                .chain(std::iter::once(&total))
                .map(|r| r[c].chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let fmt_row = |r: &[String]| -> String {
        r.iter()
            .zip(&widths)
            .map(|(s, w)| format!("{s:<w$}"))
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_string()
    };
    let mut out = fmt_row(&head) + "\n";
    out += &widths
        .iter()
        .map(|w| "-".repeat(*w))
        .collect::<Vec<_>>()
        .join("  ");
    out.push('\n');
    for r in &rows {
        out += &fmt_row(r);
        out.push('\n');
    }
    out += &fmt_row(&total);
    out.push('\n');
    for r in results {
        if let Some(n) = &r.note {
            out += &format!("trial {}: {n}\n", r.trial);
        }
    }
    out
}
