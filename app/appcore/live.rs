//! Watching a running BehaviorTree.CPP tree from the app (File > Connect to BehaviorTree.CPP…): the
//! Groot2 protocol's [`crate::groot2::Monitor`] runs on its own thread; each poll takes its tree and new
//! transitions into a [`LogView`], so the log window shows the live tree, its statuses, the transitions
//! (scrub back any time; the cursor follows the newest while it is at the end), statistics, the
//! blackboards and breakpoints set through the protocol's hooks. Native only.

use super::LogView;
use crate::btlog::{BtLog, LogNode, LogSource, Status, Transition};
use crate::groot2::{ConnectionState, Monitor, MonitorOptions, NodeStatus};
use std::collections::BTreeMap;

/// A live connection and what it has shown so far.
pub struct Live {
    monitor: Monitor,
    /// The address watched.
    pub address: String,
    /// The monitor's session (a new one on each reconnection or new tree) the view was built for.
    session: Option<u32>,
    /// Why the connection is not up, or how transitions come in.
    pub state: String,
    /// The blackboards, by name: key -> value.
    pub blackboards: BTreeMap<String, BTreeMap<String, serde_json::Value>>,
    /// Nodes with a breakpoint set through the protocol.
    pub breakpoints: Vec<u16>,
    /// Nodes stopped at their breakpoint, waiting to be released.
    pub reached: Vec<u16>,
    /// Whether the publisher takes hooks (None until known).
    pub hooks_supported: Option<bool>,
    /// Errors the monitor reported, newest last (at most 20 kept).
    pub errors: Vec<String>,
}

fn status(s: NodeStatus) -> Status {
    Status::from_byte(s.byte()).unwrap_or(Status::Idle)
}

impl Live {
    /// Connects to `address` (`HOST:PORT`, default port 1667) in the background.
    pub fn connect(address: &str) -> Result<Live, String> {
        let monitor = Monitor::start(address, MonitorOptions::default())?;
        Ok(Live {
            address: monitor.address().to_string(),
            monitor,
            session: None,
            state: "connecting…".into(),
            blackboards: BTreeMap::new(),
            breakpoints: Vec::new(),
            reached: Vec::new(),
            hooks_supported: None,
            errors: Vec::new(),
        })
    }

    /// Takes in what the monitor saw since the last poll; `view` is replaced when the tree is new.
    pub fn poll(&mut self, view: &mut Option<LogView>) {
        self.state = match self.monitor.state() {
            ConnectionState::Connecting { last_error: None } => "connecting…".into(),
            ConnectionState::Connecting {
                last_error: Some(e),
            } => format!("reconnecting ({e})"),
            ConnectionState::Connected { recording: true } => {
                "connected: every transition (recording mode)".into()
            }
            ConnectionState::Connected { recording: false } => {
                "connected: polling statuses (short transitions may be missed)".into()
            }
        };
        if let Some(tree) = self.monitor.tree() {
            if self.session != Some(tree.session) {
                self.session = Some(tree.session);
                let nodes = tree
                    .served
                    .nodes
                    .values()
                    .map(|n| LogNode {
                        uid: n.uid,
                        path: n.path.clone(),
                        kind: n.tag.clone(),
                        name: n.name.clone(),
                        parent: n.parent,
                        subtree: String::new(),
                    })
                    .collect();
                let log = BtLog {
                    source: LogSource::Live {
                        address: self.address.clone(),
                    },
                    xml: tree.served.xml.clone(),
                    nodes,
                    start_us: 0,
                    transitions: Vec::new(),
                    truncated: None,
                };
                *view = Some(LogView::live(&self.address, log));
                self.breakpoints.clear();
            }
        }
        let new = self.monitor.take_transitions();
        if let Some(v) = view.as_mut() {
            let follow = v.cursor >= v.log().end() - 1e-9;
            let log = &mut v.sessions[0];
            for t in new {
                if Some(t.session) != self.session {
                    continue;
                }
                log.transitions.push(Transition {
                    t: t.time_us as f64 / 1e6,
                    uid: t.uid,
                    path: t.path,
                    from: status(t.from),
                    to: status(t.to),
                });
            }
            if follow {
                v.cursor = v.log().end();
            }
        }
        self.blackboards = self.monitor.blackboards();
        self.reached = self.monitor.breakpoints_reached().into_iter().collect();
        self.hooks_supported = self.monitor.hooks_supported();
        self.errors.extend(self.monitor.take_errors());
        let n = self.errors.len();
        if n > 20 {
            self.errors.drain(..n - 20);
        }
    }

    /// Sets or removes a breakpoint on `uid` through the protocol's hooks.
    pub fn toggle_breakpoint(&mut self, uid: u16) {
        if let Some(i) = self.breakpoints.iter().position(|&u| u == uid) {
            self.breakpoints.remove(i);
            self.monitor.remove_breakpoint(uid);
        } else {
            self.breakpoints.push(uid);
            self.monitor.set_breakpoint(uid);
        }
    }

    /// Lets a node stopped at its breakpoint go on with the result given (SUCCESS or FAILURE), as
    /// Groot2's buttons do.
    pub fn release(&mut self, uid: u16, success: bool) {
        let result = if success {
            NodeStatus::Success
        } else {
            NodeStatus::Failure
        };
        self.monitor.release_breakpoint(uid, result);
    }

    /// Stops the monitor's thread.
    pub fn stop(&mut self) {
        self.monitor.stop();
    }
}
