//! The static verifier: checks a tree against the action definitions and the scene before anything runs.
//!
//! # Per-node checks (every node of every root, reachable or not)
//! - an `action`/`condition` call whose name is not defined (with a "did you mean" when one is close);
//! - a wrong number of arguments;
//! - an argument naming an object (type such as `cup` or instance such as `cup_1`), asset or location the
//!   scene lacks (checked only against sections the scene has; the location `current_loc` of the paper's
//!   prompts is always accepted);
//! - an asset used at a location that `location_asset_relations` does not relate it to;
//! - action/condition mismatch: a definition listed under `"Actions"` called as `condition [...]` is an
//!   error, and so is a condition that has effects (GoalCheck navigates) called as a condition. A
//!   definition listed under `"Conditions"` may be called as `action [...]`: the paper's template does this
//!   with GoalCheck, and a visual check works either way;
//! - `branch` to a root that does not exist; `parallel`/`race`/`all` running effectful robot actions in
//!   more than one branch (a warning: one robot does one thing at a time).
//!
//! # Path checks (preconditions on every path)
//! The main root is interpreted abstractly over sets of symbolic states (robot location known or unknown,
//! hand empty / holding X / unknown, assets open or closed), each with the shortest path of outcomes that
//! reaches it. Both outcomes of every action and condition are followed. Semantics:
//! - **success** of a node applies its definition's effects;
//! - **failure of an action** (decided here, not in the files): every state component its effects touch
//!   is *either unchanged or as the effects set it* — the action may have got part of the way — and an
//!   action that moves the robot may also have stopped between places (location unknown). So a failed
//!   `PickUp(cup)` leaves the hand empty or holding the cup, a failed `ThrowAway(cup)` leaves the cup in
//!   hand or gone, a failed `PourIntoBucket` leaves the cup in hand. Conditions without effects change
//!   nothing either way;
//! - sequence / selector: children in order, stopping at the first failure / success; unreachable
//!   children are not analysed;
//! - retry / repeat: the child again from the failure / success states, iterated to a fixed point (at
//!   most the given count); an unbounded retry never fails, an unbounded repeat never succeeds;
//! - flip swaps outcomes, succeed / fail merge them; lotto may pick any child; wait succeeds (an unbounded
//!   wait never resolves); branch inlines the named root (a circular reference is reported, not followed);
//! - parallel / race / all, conservatively: every child may start in any state the others can reach while
//!   running (a fixed point), and the outcomes are joined;
//! - a `while` / `until` guard may abort its node in any state seen while it runs.
//!
//! A precondition is reported when some state reaching the node does not satisfy it (unknown counts as not
//! satisfied), with the path to that state. The robot starts with an empty hand at an unknown location
//! unless the scene's `simulation.robot` says otherwise ([`Options::from_environment`]).
//!
//! # The paper's tree and the retry hazard
//! In the paper's tree a retry of the main sequence can start with the cup still in hand: when
//! PourIntoBucket fails, or when both visual checks come out false, or when ThrowAway fails before letting
//! go. A PickUp requiring `hand_empty` would then be flagged, and rightly so for an executor that grasps
//! again. This project resolves it in the definitions: PickUp's precondition is
//! `hand_empty or holding(@object)` and the executor must treat a PickUp of the object already in hand as
//! done (succeed at once). The retry then re-examines the cup in hand, which is what the template intends,
//! and the paper's tree verifies clean honestly; picking up a *different* object with a full hand is still
//! reported.

mod checks;
mod flow;
mod state;

pub use crate::scene::Severity;

use crate::actions::ActionSet;
use crate::scene::Environment;
use crate::tree::{Arg, NodeId, Tree};
use state::{Hand, Loc, States, Sym};
use std::fmt;

/// The location name the paper's prompts use for "where the robot already is": always accepted, and
/// `robot_at(current_loc)` always holds.
pub const CURRENT_LOCATION: &str = "current_loc";

/// One problem found in a tree.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Finding {
    /// Error or warning.
    pub severity: Severity,
    /// The node concerned.
    pub node: Option<NodeId>,
    /// 1-based line of the node in its source text; 0 when the tree was not parsed from text.
    pub line: u32,
    /// 1-based column of the node; 0 when unknown.
    pub col: u32,
    /// What is wrong, starting with the call, e.g. `ThrowAway(cup, trash_can, trash_area): ...`.
    pub message: String,
    /// For path-dependent findings: the outcomes that lead to the problem, first to last.
    pub path: Vec<String>,
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "{}:{}: ", self.line, self.col)?;
        }
        write!(f, "{}: {}", self.severity, self.message)?;
        if !self.path.is_empty() {
            write!(f, " (path: {})", self.path.join(" -> "))?;
        }
        Ok(())
    }
}

/// What the robot holds when the tree starts.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum HandStart {
    /// Nothing (the default).
    #[default]
    Empty,
    /// This object.
    Holding(String),
    /// Not known.
    Unknown,
}

/// The start state the path checks assume.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Options {
    /// Where the robot starts; `None` = unknown.
    pub initial_location: Option<String>,
    /// What the hand holds at the start.
    pub initial_hand: HandStart,
    /// Skip the path checks (per-node checks only).
    pub skip_paths: bool,
}

impl Options {
    /// The start described by the scene's `simulation.robot` (location and held instance), else an empty
    /// hand at an unknown location.
    pub fn from_environment(env: &Environment) -> Options {
        let robot = env.sim().and_then(|s| s.robot_start());
        Options {
            initial_location: robot.and_then(|r| r.location.clone()),
            initial_hand: match robot.and_then(|r| r.holding.clone()) {
                Some(h) => HandStart::Holding(h),
                None => HandStart::Empty,
            },
            skip_paths: false,
        }
    }
}

/// Verifies a tree with the start state taken from the scene ([`Options::from_environment`]).
pub fn verify(tree: &Tree, actions: &ActionSet, env: &Environment) -> Vec<Finding> {
    verify_with(tree, actions, env, &Options::from_environment(env))
}

/// Verifies a tree from the given start state. Findings come sorted by position.
pub fn verify_with(
    tree: &Tree,
    actions: &ActionSet,
    env: &Environment,
    options: &Options,
) -> Vec<Finding> {
    let mut out = checks::nodes(tree, actions, env);
    if !options.skip_paths {
        if let Some(root) = tree.main_root() {
            let start = Sym {
                loc: match &options.initial_location {
                    Some(l) => Loc::At(l.clone()),
                    None => Loc::Unknown,
                },
                hand: match &options.initial_hand {
                    HandStart::Empty => Hand::Empty,
                    HandStart::Holding(h) => Hand::Holding(h.clone()),
                    HandStart::Unknown => Hand::Unknown,
                },
                open: flow::initial_open(env),
            };
            let mut f = flow::Flow::new(tree, actions, env);
            f.run(root, &States::single(start));
            out.extend(checks::preconditions(tree, actions, env, &f.incoming));
            out.extend(f.findings);
        }
    }
    let mut seen = std::collections::HashSet::new();
    out.retain(|f| seen.insert((f.node, f.message.clone())));
    out.sort_by(|a, b| {
        (a.line, a.col, a.node, a.severity).cmp(&(b.line, b.col, b.node, b.severity))
    });
    out
}

/// Whether any finding is an error.
pub fn has_errors(findings: &[Finding]) -> bool {
    findings.iter().any(|f| f.severity == Severity::Error)
}

/// A call as findings show it: `PickUp(cup, table, table_area)`.
pub fn call_label(name: &str, args: &[Arg]) -> String {
    let args: Vec<String> = args
        .iter()
        .map(|a| match a.as_text() {
            Some(t) => t.to_string(),
            None => a.to_string(),
        })
        .collect();
    format!("{name}({})", args.join(", "))
}

pub(crate) fn finding_at(
    tree: &Tree,
    id: NodeId,
    severity: Severity,
    message: String,
    path: Vec<String>,
) -> Finding {
    let span = tree.get(id).and_then(|n| n.span);
    Finding {
        severity,
        node: Some(id),
        line: span.map_or(0, |s| s.line),
        col: span.map_or(0, |s| s.col),
        message,
        path,
    }
}
