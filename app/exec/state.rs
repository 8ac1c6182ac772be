//! The four node states of Mistreevous.

use serde::{Deserialize, Serialize};
use std::fmt;

/// The state of one node instance, as Mistreevous reports it.
///
/// Every node starts `Ready`; leaves move to `Running`, `Succeeded` or `Failed` when updated, and parents follow
/// their children. Serialised as the lowercase strings `"ready"`, `"running"`, `"succeeded"`, `"failed"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum State {
    /// Not started in the current run (or reset).
    #[default]
    Ready,
    /// Started and not yet resolved; it is updated again on the next step.
    Running,
    /// Resolved with success.
    Succeeded,
    /// Resolved with failure.
    Failed,
}

impl State {
    /// Whether the state is `Succeeded` or `Failed`: a resolved node is skipped by its parent until reset.
    pub fn is_resolved(self) -> bool {
        matches!(self, State::Succeeded | State::Failed)
    }

    /// The lowercase name used in traces and JSON (`"ready"`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            State::Ready => "ready",
            State::Running => "running",
            State::Succeeded => "succeeded",
            State::Failed => "failed",
        }
    }

    /// Parses the lowercase name; also accepts Mistreevous's own `"mistreevous.running"` spelling.
    pub fn parse(text: &str) -> Option<State> {
        let t = text.strip_prefix("mistreevous.").unwrap_or(text);
        match t {
            "ready" => Some(State::Ready),
            "running" => Some(State::Running),
            "succeeded" => Some(State::Succeeded),
            "failed" => Some(State::Failed),
            _ => None,
        }
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}
