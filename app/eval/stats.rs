//! Counting trials: k/N with 95% Wilson score intervals, failure classes, and confusion matrices of
//! visual checks per claim kind.

use super::record::{Answer, FailureClass, RunInfo, TrialRecord};
use std::collections::BTreeMap;

/// z for a two-sided 95% interval.
const Z95: f64 = 1.959_963_984_540_054;

/// The 95% Wilson score interval of `k` successes in `n` trials, as fractions; `(0, 1)` when `n` is 0.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// k of n with its interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rate {
    /// Successes.
    pub k: usize,
    /// Trials.
    pub n: usize,
    /// Lower bound of the 95% interval.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl Rate {
    /// `k` of `n`.
    pub fn new(k: usize, n: usize) -> Rate {
        let (lo, hi) = wilson(k, n);
        Rate { k, n, lo, hi }
    }

    /// k/n as a fraction (0 when n is 0).
    pub fn p(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.k as f64 / self.n as f64
        }
    }

    /// Whether the two intervals do not overlap.
    pub fn differs(&self, other: &Rate) -> bool {
        self.n > 0 && other.n > 0 && (self.hi < other.lo || other.hi < self.lo)
    }

    /// `k/n (p%, 95% CI lo-hi%)`.
    pub fn text(&self) -> String {
        format!(
            "{}/{} ({:.0}%, 95% CI {:.0}-{:.0}%)",
            self.k,
            self.n,
            self.p() * 100.0,
            self.lo * 100.0,
            self.hi * 100.0
        )
    }
}

/// The numbers of one case (or of all cases together).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The case's name (`overall` for all).
    pub name: String,
    /// Trials counted.
    pub trials: usize,
    /// Per criterion, in order.
    pub criteria: Vec<(String, Rate)>,
    /// Every criterion met.
    pub success: Rate,
    /// Trials per failure class.
    pub failures: BTreeMap<FailureClass, usize>,
    /// Model calls made.
    pub model_calls: u64,
}

fn summarise(name: &str, order: &[String], recs: &[&TrialRecord]) -> Summary {
    let n = recs.len();
    let criteria = order
        .iter()
        .map(|c| {
            let k = recs
                .iter()
                .filter(|r| r.criteria.get(c) == Some(&true))
                .count();
            let m = recs.iter().filter(|r| r.criteria.contains_key(c)).count();
            (c.clone(), Rate::new(k, m))
        })
        .collect();
    let mut failures = BTreeMap::new();
    for r in recs {
        if let Some(f) = r.failure {
            *failures.entry(f).or_insert(0) += 1;
        }
    }
    Summary {
        name: name.to_string(),
        trials: n,
        criteria,
        success: Rate::new(recs.iter().filter(|r| r.success).count(), n),
        failures,
        model_calls: recs.iter().map(|r| r.model_calls).sum(),
    }
}

/// One summary per case of `info` (in its order), then `overall`: criteria by name across the cases
/// that have them.
pub fn summaries(info: &RunInfo, records: &[TrialRecord]) -> Vec<Summary> {
    let mut out = Vec::new();
    let mut all_names: Vec<String> = Vec::new();
    for c in &info.cases {
        let recs: Vec<&TrialRecord> = records.iter().filter(|r| r.case == c.name).collect();
        out.push(summarise(&c.name, &c.criteria, &recs));
        for n in &c.criteria {
            if !all_names.contains(n) {
                all_names.push(n.clone());
            }
        }
    }
    let all: Vec<&TrialRecord> = records.iter().collect();
    out.push(summarise("overall", &all_names, &all));
    out
}

/// A confusion matrix of one claim kind: the perception's answer against the ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Confusion {
    /// Said yes, truth yes.
    pub yes_yes: usize,
    /// Said yes, truth no.
    pub yes_no: usize,
    /// Said no, truth yes.
    pub no_yes: usize,
    /// Said no, truth no.
    pub no_no: usize,
    /// The perception could not judge.
    pub answer_unknown: usize,
    /// The ground truth could not judge (the answer is not scored).
    pub truth_unknown: usize,
}

impl Confusion {
    /// Scored answers (both sides yes/no).
    pub fn scored(&self) -> usize {
        self.yes_yes + self.yes_no + self.no_yes + self.no_no
    }

    /// Correct scored answers.
    pub fn correct(&self) -> usize {
        self.yes_yes + self.no_no
    }
}

/// Confusion matrices per claim kind over every check of `records`.
pub fn confusion(records: &[TrialRecord]) -> BTreeMap<String, Confusion> {
    let mut out: BTreeMap<String, Confusion> = BTreeMap::new();
    for c in records.iter().flat_map(|r| &r.checks) {
        let m = out.entry(c.kind.clone()).or_default();
        match (c.answer, c.truth) {
            (_, Answer::CannotJudge) => m.truth_unknown += 1,
            (Answer::CannotJudge, _) => m.answer_unknown += 1,
            (Answer::Yes, Answer::Yes) => m.yes_yes += 1,
            (Answer::Yes, Answer::No) => m.yes_no += 1,
            (Answer::No, Answer::Yes) => m.no_yes += 1,
            (Answer::No, Answer::No) => m.no_no += 1,
        }
    }
    out
}
