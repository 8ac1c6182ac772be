//! A BehaviorTree.CPP log opened in the app (`.btlog` from FileLogger2, `.db3` from SqliteLogger, see
//! [`crate::btlog`]): its node table, a time cursor to scrub and step through the transitions, each
//! node's status at the cursor, per-node statistics and a filter by node name and time range.

use crate::btlog::{BtLog, NodeStats, Status, Transition};
use crate::tree::{Arg, Call, Node, NodeId, NodeKind, Tree};
use std::collections::HashMap;

/// A log's tree as the graph editor draws it: one node per BehaviorTree.CPP node, titled with its type
/// (`Sequence`, `SubTree`, an action's ID) and, when it differs, its name as the argument, under an
/// unnamed root; subtree instances sit under their `SubTree` node as BT.CPP nests them.
#[derive(Debug, Clone, PartialEq)]
pub struct LogGraph {
    /// The tree to draw (display only: the nodes are not MDSL nodes).
    pub tree: Tree,
    /// BT.CPP's uid of each graph node.
    pub uid: HashMap<NodeId, u16>,
    /// The graph node of each uid.
    pub node: HashMap<u16, NodeId>,
}

impl LogGraph {
    /// Builds the graph of `log`'s nodes (in their order; a node whose parent is unknown hangs under the
    /// root).
    pub fn of(log: &BtLog) -> LogGraph {
        let mut tree = Tree::new();
        let root = tree.alloc(Node::new(NodeKind::Root { name: None }));
        tree.add_root(root);
        let mut node = HashMap::new();
        let mut uid = HashMap::new();
        for n in &log.nodes {
            if node.contains_key(&n.uid) {
                continue;
            }
            let args = if n.name != n.kind && !n.name.is_empty() {
                vec![Arg::Str(n.name.clone())]
            } else {
                Vec::new()
            };
            let id = tree.alloc(Node::new(NodeKind::Action(Call {
                name: n.kind.clone(),
                args,
            })));
            node.insert(n.uid, id);
            uid.insert(id, n.uid);
        }
        // A parent comes before its children in the file (BT.CPP writes them so); one that does not (a
        // damaged or hostile file) hangs the node under the root, so the graph never has a cycle. A uid
        // seen twice keeps its first node.
        let mut seen: HashMap<u16, usize> = HashMap::new();
        for (i, n) in log.nodes.iter().enumerate() {
            seen.entry(n.uid).or_insert(i);
        }
        for (i, n) in log.nodes.iter().enumerate() {
            if seen.get(&n.uid) != Some(&i) {
                continue;
            }
            let child = node[&n.uid];
            let parent = n
                .parent
                .filter(|p| seen.get(p).is_some_and(|&j| j < i))
                .and_then(|p| node.get(&p).copied())
                .unwrap_or(root);
            tree.attach(parent, child);
        }
        LogGraph { tree, uid, node }
    }
}

/// An opened log and where the user is in it.
#[derive(Debug, Clone)]
pub struct LogView {
    /// Where it came from (the file name), for the window's title.
    pub name: String,
    /// The sessions of the file (a `.db3` can hold several; a `.btlog` one).
    pub sessions: Vec<BtLog>,
    /// The session shown.
    pub session: usize,
    /// The time shown, in seconds since the session's start.
    pub cursor: f64,
    /// Show only transitions and statistics of nodes whose path contains this (empty: all).
    pub node_filter: String,
    /// Show only transitions at or after this time.
    pub from: Option<f64>,
    /// Show only transitions at or before this time.
    pub to: Option<f64>,
}

impl LogView {
    /// Reads `bytes` (either kind of log); the error names the byte offset or the session.
    pub fn open(name: &str, bytes: &[u8]) -> Result<LogView, String> {
        let sessions = crate::btlog::read(bytes).map_err(|e| format!("{name}: {e}"))?;
        if sessions.is_empty() {
            return Err(format!("{name}: the file holds no session"));
        }
        Ok(LogView {
            name: name.to_string(),
            sessions,
            session: 0,
            cursor: 0.0,
            node_filter: String::new(),
            from: None,
            to: None,
        })
    }

    /// A view of a live tree (no transitions yet; the live monitor adds them).
    pub fn live(address: &str, log: BtLog) -> LogView {
        LogView {
            name: format!("live at {address}"),
            sessions: vec![log],
            session: 0,
            cursor: 0.0,
            node_filter: String::new(),
            from: None,
            to: None,
        }
    }

    /// The session shown.
    pub fn log(&self) -> &BtLog {
        &self.sessions[self.session.min(self.sessions.len() - 1)]
    }

    /// Each node's status at the cursor (IDLE before its first transition), in the order of the nodes.
    pub fn statuses(&self) -> Vec<(u16, Status)> {
        let log = self.log();
        let mut now: Vec<(u16, Status)> = log.nodes.iter().map(|n| (n.uid, Status::Idle)).collect();
        for t in log.transitions.iter().take_while(|t| t.t <= self.cursor) {
            if let Some(slot) = now.iter_mut().find(|(u, _)| *u == t.uid) {
                slot.1 = t.to;
            }
        }
        now
    }

    /// The session's tree as a graph ([`LogGraph`]).
    pub fn graph(&self) -> LogGraph {
        LogGraph::of(self.log())
    }

    /// Node `uid`'s transitions in time order (its history, as the inspector shows a simulated node's).
    pub fn history(&self, uid: u16) -> Vec<&Transition> {
        self.log()
            .transitions
            .iter()
            .filter(|t| t.uid == uid)
            .collect()
    }

    /// Moves the cursor to the next (`forward`) or previous transition time among the filtered ones.
    pub fn step(&mut self, forward: bool) {
        let times: Vec<f64> = self.filtered().map(|t| t.t).collect();
        let eps = 1e-9;
        let next = if forward {
            times.iter().copied().find(|&t| t > self.cursor + eps)
        } else {
            times.iter().rev().copied().find(|&t| t < self.cursor - eps)
        };
        if let Some(t) = next {
            self.cursor = t;
        }
    }

    /// The transitions the filter lets through, in file order.
    pub fn filtered(&self) -> impl Iterator<Item = &Transition> {
        let node = Some(self.node_filter.trim()).filter(|n| !n.is_empty());
        self.log().filter(node, self.from, self.to)
    }

    /// Per-node statistics over the filter's time range, for the nodes it lets through.
    pub fn stats(&self) -> Vec<NodeStats> {
        let node = Some(self.node_filter.trim()).filter(|n| !n.is_empty());
        self.log().stats(node, self.from, self.to)
    }
}
