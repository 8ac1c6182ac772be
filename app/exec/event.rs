//! What a step reports: state changes and errors.

use super::instance::InstanceId;
use super::state::State;
use crate::tree::NodeId;
use serde::{Deserialize, Serialize};
use std::fmt;

/// One state change of one node instance during a step.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Event {
    /// The step in which it happened (1 for the first step).
    pub tick: u64,
    /// The instance whose state changed.
    pub instance: InstanceId,
    /// The tree node of that instance.
    #[serde(with = "node_id")]
    pub node: NodeId,
    /// The state before.
    pub from: State,
    /// The state after.
    pub to: State,
    /// Why, when known: the reason an action gave for failing ([`super::LeafStatus::FailedWith`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// An error that stopped a step, as a throwing agent function stops Mistreevous's `step()`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepError {
    /// The instance being updated when the error arose, when there is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instance: Option<InstanceId>,
    /// What went wrong.
    pub message: String,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "error stepping tree: {}", self.message)
    }
}

impl std::error::Error for StepError {}

/// The result of one step: every state change in order, the root's state afterwards, and the error if the
/// step was cut short (the states reached so far stay; the tree can be stepped again).
#[derive(Debug, Clone, PartialEq, Eq)]
#[must_use]
pub struct StepReport {
    /// The step number.
    pub tick: u64,
    /// The main root's state after the step.
    pub root: State,
    /// The state changes in the order they happened.
    pub events: Vec<Event>,
    /// The error that stopped the step, if any.
    pub error: Option<StepError>,
    /// The step stopped at a condition that could not be answered yet; the next step resumes it.
    pub suspended: bool,
}

pub(crate) mod node_id {
    use crate::tree::NodeId;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(id: &NodeId, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u32(id.0)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<NodeId, D::Error> {
        u32::deserialize(d).map(NodeId)
    }
}
