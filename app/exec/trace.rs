//! A whole run as JSON lines, and replay of it: the data behind a timeline.
//!
//! Format (one JSON object per line, `"type"` first):
//!
//! ```text
//! {"type":"header","version":1,"tree_hash":"…","seed":7,"instances":[{"node":0,"parent":null,"label":"root"},…]}
//! {"type":"event","tick":1,"instance":0,"node":0,"from":"ready","to":"running"}
//! {"type":"step","tick":1,"root":"running"}
//! {"type":"step","tick":2,"root":"running","error":{"instance":3,"message":"…"}}
//! ```
//!
//! The header lists the instances in pre-order (see [`super::InstanceId`]); each step writes its events, then
//! a `step` line closing the tick. Replaying events up to a tick gives every instance's state after that step
//! (each query replays from the start: linear in the number of events).

use super::event::{Event, StepError, StepReport};
use super::instance::InstanceId;
use super::state::State;
use crate::tree::NodeId;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// One instance as a trace header describes it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TraceInstance {
    /// The tree node of the instance.
    #[serde(with = "super::event::node_id")]
    pub node: NodeId,
    /// The parent instance.
    pub parent: Option<InstanceId>,
    /// The branch nodes the instance stands in for (see [`super::Instance::branches`]); usually empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty", with = "node_ids")]
    pub branches: Vec<NodeId>,
    /// A short label such as `action PickUp`.
    pub label: String,
}

mod node_ids {
    use crate::tree::NodeId;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(ids: &[NodeId], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(ids.iter().map(|n| n.0))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<NodeId>, D::Error> {
        Vec::<u32>::deserialize(d).map(|v| v.into_iter().map(NodeId).collect())
    }
}

/// The first line of a trace: what ran.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TraceHeader {
    /// The trace format version ([`TraceHeader::VERSION`]).
    pub version: u32,
    /// A hash of the tree text the run used (see [`text_hash`]), if the caller set one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tree_hash: Option<String>,
    /// The seed of the built-in random generator, when it was used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The instances in pre-order.
    pub instances: Vec<TraceInstance>,
}

impl TraceHeader {
    /// The current trace format version.
    pub const VERSION: u32 = 1;
}

/// The end of one step in a trace: the root's state and the step's error, if any.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TraceStep {
    /// The step number.
    pub tick: u64,
    /// The main root's state after the step.
    pub root: State,
    /// The error that cut the step short.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<StepError>,
}

#[derive(Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum Line {
    Header(TraceHeader),
    Event(Event),
    Step(TraceStep),
}

/// A parse error in a trace, with the 1-based line it was found on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TraceError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "trace line {}: {}", self.line, self.message)
    }
}

impl std::error::Error for TraceError {}

/// A recorded run: the header, every event, and the end of every step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Trace {
    /// What ran.
    pub header: TraceHeader,
    /// Every state change in order (ticks never decrease).
    pub events: Vec<Event>,
    /// One entry per step, in order.
    pub steps: Vec<TraceStep>,
}

/// FNV-1a 64-bit hash of a text, as 16 hex digits: identifies the tree text a trace was made from.
pub fn text_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

impl Trace {
    /// An empty trace with this header (usually [`super::Executor::trace_header`]).
    pub fn new(header: TraceHeader) -> Self {
        Trace {
            header,
            events: Vec::new(),
            steps: Vec::new(),
        }
    }

    /// Appends a step's events and its end.
    pub fn push_step(&mut self, report: &StepReport) {
        self.events.extend(report.events.iter().cloned());
        self.steps.push(TraceStep {
            tick: report.tick,
            root: report.root,
            error: report.error.clone(),
        });
    }

    /// Appends events that happened outside a step (those [`super::Executor::reset`] returns).
    pub fn push_events(&mut self, events: &[Event]) {
        self.events.extend(events.iter().cloned());
    }

    /// The last recorded tick (0 before any step).
    pub fn last_tick(&self) -> u64 {
        self.steps.last().map_or(0, |s| s.tick)
    }

    /// The trace as JSON lines: the header, then per step its events and its `step` line.
    pub fn to_jsonl(&self) -> String {
        let mut out = String::new();
        let mut push = |line: &Line| {
            out.push_str(&serde_json::to_string(line).expect("trace lines serialise"));
            out.push('\n');
        };
        push(&Line::Header(self.header.clone()));
        let mut e = 0;
        for step in &self.steps {
            while e < self.events.len() && self.events[e].tick <= step.tick {
                push(&Line::Event(self.events[e].clone()));
                e += 1;
            }
            push(&Line::Step(step.clone()));
        }
        for ev in &self.events[e..] {
            push(&Line::Event(ev.clone()));
        }
        out
    }

    /// Parses JSON lines written by [`Trace::to_jsonl`]. Checks that the header comes first, that instances
    /// exist, that ticks never decrease and that each event's `from` is the state replay has reached; errors
    /// name the line. Blank lines are ignored.
    pub fn from_jsonl(text: &str) -> Result<Trace, TraceError> {
        let mut trace: Option<Trace> = None;
        let mut states: Vec<State> = Vec::new();
        let mut tick = 0u64;
        for (k, raw) in text.lines().enumerate() {
            let n = k + 1;
            let fail = |message: String| TraceError { line: n, message };
            if raw.trim().is_empty() {
                continue;
            }
            let line: Line = serde_json::from_str(raw).map_err(|e| fail(e.to_string()))?;
            match (line, trace.as_mut()) {
                (Line::Header(h), None) => {
                    if h.version != TraceHeader::VERSION {
                        return Err(fail(format!("unsupported trace version {}", h.version)));
                    }
                    for (i, inst) in h.instances.iter().enumerate() {
                        if inst.parent.is_some_and(|p| p.index() >= i) {
                            return Err(fail(format!(
                                "instance {i} has parent {} which does not precede it",
                                inst.parent.map_or(0, |p| p.0)
                            )));
                        }
                    }
                    states = vec![State::Ready; h.instances.len()];
                    trace = Some(Trace::new(h));
                }
                (Line::Header(_), Some(_)) => return Err(fail("a second header".into())),
                (_, None) => return Err(fail("expected the header first".into())),
                (Line::Event(ev), Some(t)) => {
                    if ev.tick < tick {
                        return Err(fail(format!("tick {} after tick {tick}", ev.tick)));
                    }
                    if let Some(s) = t.steps.last().filter(|s| ev.tick <= s.tick) {
                        return Err(fail(format!(
                            "an event of tick {} after the step line that closed tick {}",
                            ev.tick, s.tick
                        )));
                    }
                    let Some(inst) = t.header.instances.get(ev.instance.index()) else {
                        return Err(fail(format!("no instance {}", ev.instance.0)));
                    };
                    if inst.node != ev.node {
                        return Err(fail(format!(
                            "instance {} is node {}, not {}",
                            ev.instance.0, inst.node.0, ev.node.0
                        )));
                    }
                    let cur = states[ev.instance.index()];
                    if cur != ev.from {
                        return Err(fail(format!(
                            "instance {} is {cur} at this point, not {}",
                            ev.instance.0, ev.from
                        )));
                    }
                    states[ev.instance.index()] = ev.to;
                    tick = ev.tick;
                    t.events.push(ev);
                }
                (Line::Step(s), Some(t)) => {
                    if s.tick < tick || t.steps.last().is_some_and(|l| l.tick >= s.tick) {
                        return Err(fail(format!("step {} out of order", s.tick)));
                    }
                    if s.root != states.first().copied().unwrap_or_default() {
                        return Err(fail(format!(
                            "step {} says the root is {} but its events leave it {}",
                            s.tick,
                            s.root,
                            states.first().copied().unwrap_or_default()
                        )));
                    }
                    tick = s.tick;
                    t.steps.push(s);
                }
            }
        }
        trace.ok_or(TraceError {
            line: 1,
            message: "empty trace: expected a header".into(),
        })
    }

    /// Every instance's state after step `tick` (indexed by [`InstanceId`]); tick 0 is the start, all `Ready`.
    pub fn states_at(&self, tick: u64) -> Vec<State> {
        let mut states = vec![State::Ready; self.header.instances.len()];
        let end = self.events.partition_point(|e| e.tick <= tick);
        for e in &self.events[..end] {
            if let Some(s) = states.get_mut(e.instance.index()) {
                *s = e.to;
            }
        }
        states
    }

    /// The state shown for each tree node after step `tick`: that of its first instance in pre-order, with
    /// branch nodes showing the instance that stands in for them (the rule of [`super::Executor::state`]).
    pub fn node_states_at(&self, tick: u64) -> BTreeMap<NodeId, State> {
        let states = self.states_at(tick);
        let mut out = BTreeMap::new();
        for (inst, state) in self.header.instances.iter().zip(states) {
            for &n in inst.branches.iter().chain(std::iter::once(&inst.node)) {
                out.entry(n).or_insert(state);
            }
        }
        out
    }

    /// The events of one step, in order.
    pub fn events_at(&self, tick: u64) -> &[Event] {
        let start = self.events.partition_point(|e| e.tick < tick);
        let end = self.events.partition_point(|e| e.tick <= tick);
        &self.events[start..end]
    }
}
