//! What an evaluation stores: one record per trial (the row of `results.json`), the visual checks it
//! measured, and the run's description (`run.json`) the report and `merge` read.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// Why a trial missed a criterion, the first that applies in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureClass {
    /// Planning gave no tree: the reply could not be read or compiled.
    NoTree,
    /// The reply compiled, but the verifier found errors.
    VerifierErrors,
    /// A visual check was answered differently from the ground truth.
    PerceptionMisjudged,
    /// A tick, simulated-time or model-call limit stopped the run.
    LimitReached,
    /// The tree ran with correct perception and still missed a criterion (a failed step, physics).
    PhysicsFailed,
}

impl FailureClass {
    /// Every class in report order.
    pub const ALL: [FailureClass; 5] = [
        FailureClass::NoTree,
        FailureClass::VerifierErrors,
        FailureClass::PerceptionMisjudged,
        FailureClass::LimitReached,
        FailureClass::PhysicsFailed,
    ];

    /// The class as the report names it.
    pub fn label(self) -> &'static str {
        match self {
            FailureClass::NoTree => "no tree",
            FailureClass::VerifierErrors => "verifier errors",
            FailureClass::PerceptionMisjudged => "perception misjudged",
            FailureClass::LimitReached => "limit reached",
            FailureClass::PhysicsFailed => "physics failed",
        }
    }

    /// The snake_case name used in files.
    pub fn key(self) -> &'static str {
        match self {
            FailureClass::NoTree => "no_tree",
            FailureClass::VerifierErrors => "verifier_errors",
            FailureClass::PerceptionMisjudged => "perception_misjudged",
            FailureClass::LimitReached => "limit_reached",
            FailureClass::PhysicsFailed => "physics_failed",
        }
    }
}

/// An answer to a visual check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Answer {
    /// The statement holds.
    Yes,
    /// It does not.
    No,
    /// The evaluator could not tell.
    CannotJudge,
}

/// One visual check of a trial: what the perception answered and what the ground truth says for the same
/// claim in the same world state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckRecord {
    /// The node's text.
    pub question: String,
    /// The claim kind: liquid, emptiness, on/in, clean, open (or `other`).
    pub kind: String,
    /// The perception's answer.
    pub answer: Answer,
    /// Its reason.
    pub reason: String,
    /// The ground truth's answer.
    pub truth: Answer,
    /// The ground truth's reason.
    pub truth_reason: String,
    /// Simulated seconds when asked.
    pub time: f64,
    /// The image the model saw, relative to the run folder (VLM checks only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<String>,
    /// A small copy of it for the report.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumbnail: Option<String>,
}

impl CheckRecord {
    /// Whether the answer is yes/no and differs from a yes/no truth.
    pub fn misjudged(&self) -> bool {
        matches!(
            (self.answer, self.truth),
            (Answer::Yes, Answer::No) | (Answer::No, Answer::Yes)
        )
    }
}

/// One trial: a row of `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// The case's name.
    pub case: String,
    /// Trial number within the case, from 1.
    pub trial: usize,
    /// The seed it ran with (simulation and variations).
    pub seed: u64,
    /// The model that planned and answered (`tree:FILE` for a fixed-tree baseline).
    pub model: String,
    /// Hash of the prompt files used.
    pub prompts_hash: String,
    /// Hash of the case's definition (scene, instruction, criteria, perception, variations, tree).
    pub config_hash: String,
    /// The perception used.
    pub perception: String,
    /// Whether this trial produced a tree that parsed, compiled and verified.
    pub valid_tree: bool,
    /// Each criterion, in the experiment's order.
    pub criteria: BTreeMap<String, bool>,
    /// The criteria names in the experiment's order (the map above is sorted by name).
    pub criteria_order: Vec<String>,
    /// Whether every criterion held.
    pub success: bool,
    /// Why not, when not.
    pub failure: Option<FailureClass>,
    /// Ticks of the run (0 when nothing ran).
    pub ticks: u64,
    /// Simulated seconds.
    pub sim_time: f64,
    /// Model calls made (planning and visual checks).
    pub model_calls: u64,
    /// Tokens used by the trial's model calls (planning and visual checks), summed from the `usage` the
    /// server reported; `None` when no reply of the trial carried a count.
    pub tokens: Option<u64>,
    /// Why the run stopped early, or why planning failed.
    pub note: Option<String>,
    /// The variations drawn.
    pub variation: Value,
    /// The visual checks.
    pub checks: Vec<CheckRecord>,
    /// The tree that ran (MDSL), if any.
    pub tree: Option<String>,
    /// The model exchanges of this trial (images shortened; no credentials), for replay.
    #[serde(default)]
    pub exchanges: Vec<crate::model::Exchange>,
}

impl TrialRecord {
    /// The resume key: case, trial, seed, model, prompts hash and case definition.
    pub fn key(&self) -> String {
        trial_key(
            &self.case,
            self.trial,
            self.seed,
            &self.model,
            &self.prompts_hash,
            &self.config_hash,
        )
    }

    /// The row for `results.json` (without the stored exchanges, the tree and the check images).
    pub fn to_result_json(&self) -> Value {
        let crit: serde_json::Map<String, Value> = self
            .criteria_order
            .iter()
            .map(|n| (n.clone(), Value::Bool(self.criteria.get(n) == Some(&true))))
            .collect();
        serde_json::json!({
            "case": self.case, "trial": self.trial, "seed": self.seed, "model": self.model,
            "prompts_hash": self.prompts_hash, "perception": self.perception,
            "valid_tree": self.valid_tree, "criteria": crit, "success": self.success,
            "failure": self.failure.map(FailureClass::key), "ticks": self.ticks,
            "sim_time": self.sim_time, "model_calls": self.model_calls, "tokens": self.tokens,
            "note": self.note, "variation": self.variation,
            "checks": self.checks.iter().map(|c| serde_json::json!({
                "question": c.question, "kind": c.kind, "answer": c.answer, "truth": c.truth,
                "image": c.image})).collect::<Vec<_>>(),
        })
    }
}

/// The key a finished trial is stored under; see [`TrialRecord::key`].
pub fn trial_key(
    case: &str,
    trial: usize,
    seed: u64,
    model: &str,
    prompts_hash: &str,
    config_hash: &str,
) -> String {
    format!("{case}\u{1f}{trial}\u{1f}{seed}\u{1f}{model}\u{1f}{prompts_hash}\u{1f}{config_hash}")
}

/// One case as `run.json` describes it, for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseInfo {
    /// The case's name.
    pub name: String,
    /// Its scene folder as given.
    pub scene: String,
    /// Its instruction.
    pub instruction: String,
    /// Its criteria names in order.
    pub criteria: Vec<String>,
    /// Trials of the whole case (all shards).
    pub trials: usize,
    /// Its perception.
    pub perception: String,
}

/// `run.json`: what was evaluated, so a report or a merge can be made from the folder alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// The suite's name.
    pub suite: String,
    /// Its description.
    pub description: String,
    /// The model (or `tree:FILE`).
    pub model: String,
    /// Hash of the cases' definitions: runs with the same hash can be merged.
    pub suite_hash: String,
    /// The cases.
    pub cases: Vec<CaseInfo>,
}
