//! Per-node statistics of a log: how often each node entered each status, and how long it was RUNNING.

use super::{BtLog, Status};
use std::collections::HashMap;

/// What one node did in a log (within the time window asked for).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeStats {
    /// The node's uid.
    pub uid: u16,
    /// The node's path.
    pub path: String,
    /// Seconds spent RUNNING inside the window: from each transition to RUNNING to the next transition
    /// away from it, clipped to the window; a node still RUNNING at the end counts until the window's end
    /// (or the log's last transition when the window has no end).
    pub running: f64,
    /// How many transitions into each status fell inside the window, indexed by [`Status::byte`].
    pub counts: [usize; 5],
}

impl NodeStats {
    /// The number of transitions into `status`.
    pub fn count(&self, status: Status) -> usize {
        self.counts[usize::from(status.byte())]
    }

    /// All transitions counted.
    pub fn total(&self) -> usize {
        self.counts.iter().sum()
    }
}

pub(super) fn compute(
    log: &BtLog,
    node: Option<&str>,
    from: Option<f64>,
    to: Option<f64>,
) -> Vec<NodeStats> {
    let lo = from.unwrap_or(f64::NEG_INFINITY);
    let hi = to.unwrap_or_else(|| log.end());
    let mut out: Vec<NodeStats> = log
        .nodes
        .iter()
        .filter(|n| node.is_none_or(|s| n.path.contains(s)))
        .map(|n| NodeStats {
            uid: n.uid,
            path: n.path.clone(),
            running: 0.0,
            counts: [0; 5],
        })
        .collect();
    let index: HashMap<u16, usize> = out.iter().enumerate().map(|(i, s)| (s.uid, i)).collect();
    let mut since: HashMap<u16, f64> = HashMap::new();
    let clip = |a: f64, b: f64| (b.min(hi) - a.max(lo)).max(0.0);
    for t in &log.transitions {
        let Some(&i) = index.get(&t.uid) else {
            continue;
        };
        if t.t >= lo && t.t <= hi {
            out[i].counts[usize::from(t.to.byte())] += 1;
        }
        if t.to == Status::Running {
            since.entry(t.uid).or_insert(t.t);
        } else if let Some(start) = since.remove(&t.uid) {
            out[i].running += clip(start, t.t);
        }
    }
    for (uid, start) in since {
        out[index[&uid]].running += clip(start, hi);
    }
    out
}
