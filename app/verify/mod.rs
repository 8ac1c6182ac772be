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
//! The main root is interpreted abstractly over sets of symbolic states (robot location, what the hand
//! holds, which assets are open), each with the shortest path of outcomes that reaches it. Both outcomes
//! of every action and condition are followed. Semantics (memory-based, as Mistreevous runs trees):
//! - **success** of a node applies its definition's effects;
//! - **failure of an action**: what its effects did is unknown. Every part of the state its effects touch
//!   is *in doubt* — unchanged (it failed before getting there) or as the effects set it (it got that far)
//!   — and an action that moves the robot may also have stopped on the way. Each possibility carries a
//!   sentence naming the action ("ThrowAway(cup, ...) let go of 'cup' before failing"). A definition may
//!   declare what a failure leaves with `"on_failure"` (e.g. `["holding(@object)"]`): the parts it names
//!   are then known. Conditions without effects change nothing either way (a failed VisualCheck is an
//!   answer, not a doubt);
//! - sequence / selector: children in order, stopping at the first failure / success (a selector's later
//!   children run only after the earlier ones failed); unreachable children are not analysed;
//! - retry / repeat: the child again from the failure / success states, iterated to a fixed point (at
//!   most the given count); an unbounded retry never fails, an unbounded repeat never succeeds;
//! - flip swaps outcomes, succeed / fail merge them; lotto may pick any child; wait succeeds (an unbounded
//!   wait never resolves); branch inlines the named root (a circular reference is reported, not followed);
//! - parallel / race / all, conservatively: every child may start in any state the others can reach while
//!   running (a fixed point), and the outcomes are joined;
//! - a `while` / `until` guard may abort its node in any state seen while it runs.
//!
//! # Three-valued preconditions: errors and warnings
//! In each state reaching a leaf, each precondition is true, false, or unknown, looking into every
//! combination of the values a failed action may have left:
//! - **false** in some state whatever the failed actions did (e.g. ThrowAway before any PickUp), or
//!   **unknown for another reason** (the start location is unknown, the hand holds "a cup" and `cup_1` is
//!   wanted, a `$property` argument): an **error**, with the path to that state;
//! - false only in some of the possibilities a failed action left: a **warning** that names the action
//!   ("holding(cup) holds unless ThrowAway(cup, trash_can, trash_area) let go of 'cup' before failing"),
//!   with the path through that failure. It is reported only when no state makes the precondition an
//!   error.
//!
//! The robot starts with an empty hand at an unknown location unless the scene's `simulation.robot` says
//! otherwise ([`Options::from_environment`]).
//!
//! # The paper's tree
//! The paper's cafe tree — PickUp, then a selector whose first child checks for liquid, pours and throws
//! the cup away and whose else child is a plain ThrowAway, inside the GoalCheck + retry template — has no
//! error: the else ThrowAway runs after the visual check failed (cup in hand), after PourIntoBucket failed
//! (its effects do not touch the hand, so the cup is still in it) or after the first ThrowAway failed;
//! only the last leaves the hand in doubt, so it is one warning naming that ThrowAway. A retry can start with the cup in hand; PickUp's
//! precondition in this project's definitions is `hand_empty or holding(@object)` and the executor treats
//! a PickUp of the object already in hand as done, so the retry re-examines the cup in hand, which is what
//! the template intends. Picking up a *different* object with a full hand is still reported.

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
            let start = Sym::known(
                match &options.initial_location {
                    Some(l) => Loc::At(l.clone()),
                    None => Loc::Unknown,
                },
                match &options.initial_hand {
                    HandStart::Empty => Hand::Empty,
                    HandStart::Holding(h) => Hand::Holding(h.clone()),
                    HandStart::Unknown => Hand::Unknown,
                },
                flow::initial_open(env),
            );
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
