//! What the caller implements: the agent's actions, conditions, guards, callbacks and clock.

use super::instance::InstanceId;
use crate::tree::{Call, NodeId};

/// Where a leaf, guard or callback call comes from, so the caller can tell instances apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LeafCtx {
    /// The step number (1 for the first step).
    pub tick: u64,
    /// The node instance being updated (for guards and callbacks: the instance that carries the attribute).
    pub instance: InstanceId,
    /// The tree node the instance was made from.
    pub node: NodeId,
    /// For actions: whether this call starts the action (the node was `Ready`); later calls poll it.
    /// Always true for conditions, false for guards and callbacks.
    pub first: bool,
}

/// What an action reports each time it is called.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LeafStatus {
    /// Still going: the action is called again on the next step (Mistreevous's `RUNNING`, `undefined`, or a
    /// pending promise).
    Running,
    /// Done, with success.
    Succeeded,
    /// Done, with failure.
    Failed,
    /// Done, with failure, and a reason that is recorded on the state-change event (for timelines and logs).
    FailedWith(String),
}

/// Which callback attribute is being called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Callback {
    /// `entry(...)`: the node is starting (it was `Ready`).
    Entry,
    /// `step(...)`: the node is being updated.
    Step,
    /// `exit(...)`: the node resolved or was aborted; Mistreevous passes `{succeeded, aborted}` as the
    /// first argument.
    Exit {
        /// The node resolved `Succeeded`.
        succeeded: bool,
        /// The node was aborted while running (by a guard or a parallel/race sibling); then `succeeded` is false.
        aborted: bool,
    },
}

/// The agent a tree runs against. Every call is non-blocking: a long action answers
/// [`LeafStatus::Running`] and is polled again on later steps.
///
/// An `Err` from any method stops the current step with an error, as a throwing agent function makes
/// Mistreevous's `step()` throw: nodes keep the states they had reached, and the tree can be stepped again.
pub trait Leaves {
    /// Starts or polls the action `call` (arguments as written; `$name` references are left for the caller to
    /// resolve). Called on every update while the action runs; `ctx.first` marks the starting call.
    fn action(&mut self, ctx: &LeafCtx, call: &Call) -> Result<LeafStatus, String>;

    /// A running action was aborted (by a guard, by a parallel/race sibling) or reset; stop it and forget it.
    fn abort(&mut self, ctx: &LeafCtx, call: &Call) {
        let _ = (ctx, call);
    }

    /// Evaluates the condition `call`, answered at once.
    fn condition(&mut self, ctx: &LeafCtx, call: &Call) -> Result<bool, String>;

    /// Whether the condition (or guard) `call` can be answered now. False suspends the step at this node
    /// until the caller steps again (a visual check waiting for a model's answer); see
    /// [`Executor::step`](super::Executor::step). Defaults to true: Mistreevous answers conditions at once.
    fn condition_ready(&mut self, ctx: &LeafCtx, call: &Call) -> bool {
        let _ = (ctx, call);
        true
    }

    /// Evaluates the condition function of a `while`/`until` guard (the raw function result: the executor
    /// inverts it for `until`). Defaults to [`Leaves::condition`], as Mistreevous looks guards up among the
    /// same agent functions.
    fn guard(&mut self, ctx: &LeafCtx, call: &Call) -> Result<bool, String> {
        self.condition(ctx, call)
    }

    /// Calls an `entry`, `step` or `exit` callback. Defaults to doing nothing.
    fn callback(&mut self, ctx: &LeafCtx, kind: Callback, call: &Call) -> Result<(), String> {
        let _ = (ctx, kind, call);
        Ok(())
    }

    /// Seconds elapsed since the previous step, the counterpart of Mistreevous's `getDeltaTime` option.
    /// Called once per update of each running `wait` node with a duration (so possibly several times a step:
    /// answer the current step's delta each time). The executor never reads a clock itself.
    fn delta_time(&mut self) -> f64;
}
