//! BehaviorTree.CPP v4 XML: export of the MDSL nodes that have an exact BT.CPP counterpart, and import of the
//! BT.CPP nodes that have an exact MDSL counterpart.
//!
//! "Exact" means: the same final outcome and the same order of leaf calls for the same leaf results, checked
//! against Mistreevous' node code and BehaviorTree.CPP 4.8's (and by `tests/btcpp.rs` against a real BT.CPP).
//! What is *not* preserved is the number of ticks: Mistreevous `repeat` and `retry` run their child at most
//! once per step, BT.CPP's `Repeat` and `RetryUntilSuccessful` loop within one tick, so `retry [3]` over an
//! always-failing child is RUNNING for three Mistreevous steps and FAILED on the fourth, while BT.CPP calls the
//! child three times in one tick and fails. Anything without such a counterpart is refused with an error
//! naming the node, rather than exported as something that behaves differently.
//!
//! | MDSL | BT.CPP v4 | notes |
//! |---|---|---|
//! | `root` | `<BehaviorTree ID="Main">` | named roots keep their name as ID |
//! | `sequence` | `<Sequence>` | restarts from the first child after a failure, as MDSL does inside `retry`; `SequenceWithMemory` does not |
//! | `selector` | `<Fallback>` | |
//! | `all` | `<ParallelAll max_failures="N">` | N = number of children: fails only if every child failed |
//! | `repeat` / `repeat [n]` | `<Repeat num_cycles="-1" / "n">` | not inside an `all` (see below) |
//! | `retry` / `retry [n]` | `<RetryUntilSuccessful num_attempts="-1" / "n">` | not inside an `all` (see below) |
//! | `flip` / `succeed` / `fail` | `<Inverter>` / `<ForceSuccess>` / `<ForceFailure>` | |
//! | `wait [ms]` | `<Sleep msec="ms"/>` | BT.CPP counts wall-clock time, Mistreevous the host's clock |
//! | `wait` | `<KeepRunningUntilFailure><AlwaysSuccess/></KeepRunningUntilFailure>` | RUNNING forever |
//! | `branch [X]` | `<SubTree ID="X" _autoremap="true"/>` | remapped so `{x}` reaches the same entries |
//! | `action [A, ...]` / `condition [C, ...]` | `<A port="..."/>`, declared in `<TreeNodesModel>` | arguments become input ports |
//! | `$x` argument | `{x}` blackboard entry | the host mirrors agent properties into the blackboard |
//!
//! Refused: `parallel` and `race` (BT.CPP's `Parallel` stops ticking the remaining children as soon as a
//! threshold is reached; Mistreevous updates every child in the step first, so leaf calls differ),
//! `repeat` / `retry` (count other than 0) anywhere below an `all`, also through branches (their extra
//! Mistreevous steps let the `all`'s other children run in between, so calls interleave differently), `lotto`
//! (no random choice in BT.CPP), ranges `[min, max]` (drawn at random), guards `while` / `until` and callbacks
//! `entry` / `exit` / `step` (BT.CPP's `_while`, `_successIf`, `_onHalted`, `_post`, ... are blackboard scripts,
//! and `_while` makes a node SKIPPED, not FAILED), `null` arguments (a port has no null), strings that BT.CPP
//! would read as a blackboard reference (`"{x}"`), and leaf names BT.CPP reserves (`Sequence`, `Sleep`, ...).
//!
//! On import the same table is read backwards; `SequenceWithMemory`, `ReactiveSequence`, `ReactiveFallback`,
//! `Parallel`, scripts, pre/post conditions and the other built-ins without an MDSL counterpart are refused
//! with their line and column.

mod export;
mod import;
mod names;

pub use export::{export, export_with, instance_name, ExportError, ExportOptions, PortNames};
pub use import::import;
pub use names::MAIN_TREE_ID;
