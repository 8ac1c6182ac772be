//! Execution of trees with Mistreevous 4.3.1 semantics, step by step, never blocking.
//!
//! - [`Executor`] expands a [`crate::tree::Tree`] (branches replaced by the referenced root's child, one
//!   [`Instance`] per node, numbered in pre-order like Mistreevous's `getTreeNodeDetails()`) and ticks it with
//!   [`Executor::step`].
//! - The caller implements [`Leaves`]: actions are polled (answer [`LeafStatus::Running`] until done),
//!   conditions and guards answer at once, callbacks are notified, time comes from [`Leaves::delta_time`].
//! - Randomness comes from [`Random`]: a seeded [`SplitMix64`] or a caller-supplied function, used exactly where
//!   Mistreevous uses its `random` option.
//! - Every state change is an [`Event`]; a [`Trace`] records a run as JSON lines and replays it.
//!
//! Node identity: the executor numbers instances in depth-first pre-order of the expanded tree ([`InstanceId`]),
//! which is the order of Mistreevous's `getTreeNodeDetails()`. A `branch [Name]` is replaced by a fresh copy
//! of the child of `root [Name]`, so a node inside a named root has one instance per branch that reaches it;
//! [`Executor::state`] answers per tree node with its first instance, [`Executor::instances_of`] lists them all.
//!
//! Errors: an `Err` from the caller's [`Leaves`] stops the step with a [`StepError`] (Mistreevous's `step()`
//! throws), leaving states as far as the step got; the next step carries on from there.
//!
//! Differences from Mistreevous, none visible through its API except the last: actions are polled instead of
//! returning promises; [`Leaves::abort`] tells the caller when a running action is aborted or reset; and when
//! an aborted promise action is restarted before its old promise settles, Mistreevous 4.3.1 lets the old
//! promise resolve the new run, while here each run only ever sees its own answers.

mod event;
mod instance;
mod leaves;
mod rng;
mod runner;
mod state;
mod trace;

pub use event::{Event, StepError, StepReport};
pub use instance::{BuildError, Instance, InstanceId, MAX_INSTANCES};
pub use leaves::{Callback, LeafCtx, LeafStatus, Leaves};
pub use rng::{Random, SplitMix64};
pub use runner::{Executor, Options};
pub use state::State;
pub use trace::{text_hash, Trace, TraceError, TraceHeader, TraceInstance, TraceStep};
