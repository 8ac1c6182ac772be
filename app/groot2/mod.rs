//! The Groot2 protocol of BehaviorTree.CPP 4 (native only): watch a running BT.CPP tree (a ROS 2 robot, a
//! Nav2 stack, any program with a `Groot2Publisher`) and serve the project's own runs the same way, so
//! Groot2 can watch them.
//!
//! - [`protocol`]: the messages and their decoding, no I/O ([`protocol::decode_reply`] and friends never
//!   panic on malformed input).
//! - [`Client`]: one blocking request/reply connection with timeouts (ZeroMQ REQ over the pure-Rust
//!   `zeromq` crate on a small tokio runtime of its own).
//! - [`Monitor`]: a background thread that connects, reads the tree, records transitions (or polls
//!   statuses), reads blackboards, sets and releases breakpoints and reconnects by itself; the UI polls it.
//! - [`Groot2Server`]: the publisher's side for the project's executor ([`ServedRun`] maps executor
//!   instances to uids).
//! - [`tree`]: reading served XML (uid -> path) and annotating an export as BT.CPP serves it.
//!
//! What the protocol looks like on the wire and what is and is not supported: `docs/groot2.md`.

mod client;
mod monitor;
pub mod msgpack;
pub mod protocol;
mod server;
pub mod tree;

pub use client::{parse_address, Client, ClientError, Notifications, ProtocolErrorWithType};
pub use monitor::{
    ConnectionState, Monitor, MonitorOptions, ObservedTransition, WatchedTree, DEFAULT_ADDRESS,
    PUBLISHER_TRANSITION_BUFFER,
};
pub use protocol::{Hook, HookPosition, NodeState, NodeStatus, ProtocolError, Transition};
pub use server::{bt_status, Groot2Server, ServedRun, ServerHandle, TRANSITION_BUFFER};
pub use tree::{NodeInfo, ServedTree};
