//! [`Groot2Server`]: serves the Groot2 protocol for a tree the project runs, so Groot2 (or
//! [`super::Monitor`], or any client) can watch it.
//!
//! A background thread answers on a ZeroMQ REP socket at the port and keeps a PUB socket bound at port + 1
//! (Groot2 subscribes there; nothing is published, since this server sets no breakpoints). The owner feeds
//! it status changes with [`ServerHandle::update`]; each is stamped with the time it arrives. Served: FULLTREE,
//! STATUS (with BT.CPP's 10 + previous status for a node back to idle), TOGGLE_RECORDING and GET_TRANSITIONS,
//! BLACKBOARD (the tables set with [`ServerHandle::set_blackboard`], MessagePack like BT.CPP), HOOKS_DUMP
//! (always empty), REMOVE_ALL_HOOKS and DISABLE_ALL_HOOKS (nothing to do). HOOK_INSERT, HOOK_REMOVE and
//! BREAKPOINT_UNLOCK are answered with an error: breakpoints are not supported.

use super::client::{endpoint, frames_of, message_of, parse_address, runtime};
use super::protocol::{
    self, BlackboardTable, NodeState, NodeStatus, ReplyHeader, RequestType, Transition, TreeId,
};
use super::tree::{annotate, parse_served_tree};
use crate::exec::{Event, Executor, State};
use crate::format::btcpp::{export_with, ExportOptions};
use crate::tree::Tree;
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use zeromq::{Socket, SocketRecv, SocketSend};

/// How many transitions the server keeps between two GET_TRANSITIONS (BT.CPP's publisher keeps 1,000).
pub const TRANSITION_BUFFER: usize = 100_000;

struct ServerState {
    tree_id: TreeId,
    xml: String,
    /// Statuses in uid order, and each uid's position.
    states: Vec<NodeState>,
    index: HashMap<u16, usize>,
    recording: Option<Instant>,
    transitions: VecDeque<Transition>,
    blackboards: BTreeMap<String, BlackboardTable>,
}

/// Starts servers; see [`Groot2Server::start`].
pub struct Groot2Server;

/// A running server. Dropping it stops the thread and closes the sockets.
pub struct ServerHandle {
    shared: Arc<Mutex<ServerState>>,
    stop: Arc<AtomicBool>,
    served: Arc<AtomicU64>,
    thread: Option<std::thread::JoinHandle<()>>,
    address: String,
    port: u16,
}

impl std::fmt::Debug for ServerHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ServerHandle")
            .field("address", &self.address)
            .finish()
    }
}

fn new_tree_id() -> TreeId {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let t = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    let c = COUNTER.fetch_add(1, Ordering::SeqCst);
    // SplitMix64 over time, process and counter: distinct per tree, no randomness needed beyond that.
    let mut x = t ^ (u64::from(std::process::id()) << 32) ^ c.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    let mut next = || {
        x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = x;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut id = [0u8; 16];
    id[..8].copy_from_slice(&next().to_le_bytes());
    id[8..].copy_from_slice(&next().to_le_bytes());
    // A version-4 UUID, as BT.CPP's CreateRandomUUID makes.
    id[6] = (id[6] & 0x4f) | 0x40;
    id[8] = (id[8] & 0xbf) | 0x80;
    id
}

fn now_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

fn states_of(xml: &str) -> Result<(Vec<NodeState>, HashMap<u16, usize>), String> {
    let served = parse_served_tree(xml)?;
    let states: Vec<NodeState> = served
        .nodes
        .keys()
        .map(|&uid| NodeState {
            uid,
            status: NodeStatus::Idle,
            idle_from: None,
        })
        .collect();
    let index = states.iter().enumerate().map(|(i, s)| (s.uid, i)).collect();
    Ok((states, index))
}

impl Groot2Server {
    /// Serves `tree_xml` (BT.CPP XML with `_uid` attributes, e.g. from [`ServedRun::new`]) at `address`:
    /// `PORT` (on 127.0.0.1) or `HOST:PORT` (`0.0.0.0:PORT` for every interface). Both `PORT` and `PORT + 1`
    /// must be free.
    pub fn start(address: &str, tree_xml: &str) -> Result<ServerHandle, String> {
        let (host, port) = parse_address(address)?;
        if port == 0 || port == u16::MAX {
            return Err(format!(
                "port {port} cannot be served: the publisher needs PORT and PORT + 1"
            ));
        }
        let (states, index) = states_of(tree_xml)?;
        let shared = Arc::new(Mutex::new(ServerState {
            tree_id: new_tree_id(),
            xml: tree_xml.to_string(),
            states,
            index,
            recording: None,
            transitions: VecDeque::new(),
            blackboards: BTreeMap::new(),
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let served = Arc::new(AtomicU64::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), String>>();
        let thread = {
            let shared = shared.clone();
            let stop = stop.clone();
            let served = served.clone();
            let rep_ep = endpoint(&host, port);
            let pub_ep = endpoint(&host, port + 1);
            std::thread::Builder::new()
                .name("groot2-server".into())
                .spawn(move || serve(rep_ep, pub_ep, shared, stop, served, ready_tx))
                .map_err(|e| format!("cannot start the server thread: {e}"))?
        };
        match ready_rx.recv_timeout(Duration::from_secs(10)) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(e);
            }
            Err(_) => return Err("the server did not start in time".into()),
        }
        Ok(ServerHandle {
            shared,
            stop,
            served,
            thread: Some(thread),
            address: format!("{host}:{port}"),
            port,
        })
    }
}

impl ServerHandle {
    fn lock(&self) -> std::sync::MutexGuard<'_, ServerState> {
        self.shared.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// `HOST:PORT` served.
    pub fn address(&self) -> &str {
        &self.address
    }

    /// The request port.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// How many requests have been answered so far.
    pub fn requests_served(&self) -> u64 {
        self.served.load(Ordering::SeqCst)
    }

    /// Waits until a client has turned recording on (TOGGLE_RECORDING `start`), at most `timeout`;
    /// whether one did.
    pub fn wait_for_recording(&self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        loop {
            if self.lock().recording.is_some() {
                return true;
            }
            if Instant::now() >= end {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// The id of the tree served now.
    pub fn tree_id(&self) -> TreeId {
        self.lock().tree_id
    }

    /// Status changes, in the order they happened, stamped now; uids the tree does not have are ignored,
    /// and so is a change to the status a node already has.
    pub fn update(&self, changes: &[(u16, NodeStatus)]) {
        let mut s = self.lock();
        let time_us = s.recording.map(|start| start.elapsed().as_micros() as u64);
        for &(uid, status) in changes {
            let Some(&i) = s.index.get(&uid) else {
                continue;
            };
            let old = s.states[i].status;
            if old == status {
                continue;
            }
            s.states[i] = NodeState {
                uid,
                status,
                idle_from: (status == NodeStatus::Idle).then_some(old),
            };
            if let Some(time_us) = time_us {
                if s.transitions.len() >= TRANSITION_BUFFER {
                    s.transitions.pop_front();
                }
                s.transitions.push_back(Transition {
                    time_us,
                    uid,
                    status,
                });
            }
        }
    }

    /// Sets statuses without recording transitions (the app jumping to another tick, say); `idle_from` is
    /// kept as given. Unknown uids are ignored.
    pub fn set_statuses(&self, states: &[NodeState]) {
        let mut s = self.lock();
        for st in states {
            if let Some(&i) = s.index.get(&st.uid) {
                s.states[i] = *st;
            }
        }
    }

    /// Sets (or replaces) the blackboard served under `name` (an empty table is served as nil).
    pub fn set_blackboard(&self, name: &str, table: BlackboardTable) {
        self.lock().blackboards.insert(name.to_string(), table);
    }

    /// Serves another tree: a new tree id (clients read the tree again), every node idle, recording off.
    pub fn set_tree(&self, tree_xml: &str) -> Result<(), String> {
        let (states, index) = states_of(tree_xml)?;
        let mut s = self.lock();
        s.tree_id = new_tree_id();
        s.xml = tree_xml.to_string();
        s.states = states;
        s.index = index;
        s.recording = None;
        s.transitions.clear();
        s.blackboards.clear();
        Ok(())
    }

    /// Stops serving and waits for the thread.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for ServerHandle {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn serve(
    rep_ep: String,
    pub_ep: String,
    shared: Arc<Mutex<ServerState>>,
    stop: Arc<AtomicBool>,
    served: Arc<AtomicU64>,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
) {
    let rt = match runtime() {
        Ok(rt) => rt,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    rt.block_on(async move {
        let mut rep = zeromq::RepSocket::new();
        if let Err(e) = rep.bind(&rep_ep).await {
            let _ = ready.send(Err(format!("cannot listen on {rep_ep}: {e}")));
            return;
        }
        let mut publisher = zeromq::PubSocket::new();
        if let Err(e) = publisher.bind(&pub_ep).await {
            let _ = ready.send(Err(format!("cannot listen on {pub_ep}: {e}")));
            return;
        }
        let _ = ready.send(Ok(()));
        while !stop.load(Ordering::SeqCst) {
            let msg = match tokio::time::timeout(Duration::from_millis(50), rep.recv()).await {
                Err(_) => continue,
                Ok(Err(_)) => {
                    // A client that went away mid-request; the socket serves the others.
                    continue;
                }
                Ok(Ok(m)) => m,
            };
            let frames = frames_of(msg);
            let reply = {
                let mut s = shared.lock().unwrap_or_else(|p| p.into_inner());
                answer(&mut s, &frames)
            };
            let _ = tokio::time::timeout(Duration::from_secs(1), rep.send(message_of(reply))).await;
            served.fetch_add(1, Ordering::SeqCst);
        }
        let _ = rep.close().await;
        let _ = publisher.close().await;
    });
}

/// The reply frames to one request, as BT.CPP's publisher would give them for this state.
fn answer(s: &mut ServerState, frames: &[Vec<u8>]) -> Vec<Vec<u8>> {
    // As BT.CPP's publisher reads a request: a 6-byte header (the protocol byte is not checked), a known
    // type, exactly two frames for the types that take a payload, extra frames ignored for the others.
    let Some(first) = frames
        .first()
        .filter(|f| f.len() == protocol::REQUEST_HEADER_LEN)
    else {
        return protocol::encode_error("wrong request header");
    };
    let Some(kind) = RequestType::from_byte(first[1]) else {
        return protocol::encode_error("Request not recognized");
    };
    let header = protocol::RequestHeader {
        kind,
        id: u32::from_le_bytes([first[2], first[3], first[4], first[5]]),
    };
    let payload = if kind.takes_payload() {
        if frames.len() != 2 {
            return protocol::encode_error("must be 2 parts message");
        }
        Some(frames[1].clone())
    } else {
        None
    };
    let head = ReplyHeader {
        request: header,
        tree_id: s.tree_id,
    }
    .encode()
    .to_vec();
    let body: Option<Vec<u8>> = match header.kind {
        RequestType::FullTree => Some(s.xml.clone().into_bytes()),
        RequestType::Status => Some(protocol::encode_status(&s.states)),
        RequestType::Blackboard => {
            let names =
                String::from_utf8_lossy(payload.as_deref().unwrap_or_default()).into_owned();
            let picked: BTreeMap<String, BlackboardTable> = names
                .split(';')
                .filter_map(|n| s.blackboards.get(n).map(|t| (n.to_string(), t.clone())))
                .collect();
            if picked.is_empty() {
                // BT.CPP dumps an empty JSON (null) when no name matches.
                Some(vec![0xc0])
            } else {
                Some(protocol::encode_blackboards(&picked))
            }
        }
        RequestType::ToggleRecording => match payload.as_deref() {
            Some(b"start") => {
                s.recording = Some(Instant::now());
                s.transitions.clear();
                Some(now_us().to_string().into_bytes())
            }
            Some(b"stop") => {
                s.recording = None;
                None
            }
            _ => return protocol::encode_error("toggle_recording takes 'start' or 'stop'"),
        },
        RequestType::GetTransitions => {
            let ts: Vec<Transition> = s.transitions.drain(..).collect();
            Some(protocol::encode_transitions(&ts))
        }
        RequestType::HooksDump => Some(b"[]".to_vec()),
        RequestType::RemoveAllHooks | RequestType::DisableAllHooks => None,
        RequestType::HookInsert | RequestType::HookRemove | RequestType::BreakpointUnlock => {
            return protocol::encode_error("breakpoints are not supported by BT Builder's server")
        }
        RequestType::BreakpointReached => return protocol::encode_error("Request not recognized"),
    };
    let mut out = vec![head];
    out.extend(body);
    out
}

/// BT.CPP's status for a Mistreevous state: ready is IDLE, running RUNNING, succeeded SUCCESS, failed
/// FAILURE.
pub fn bt_status(s: State) -> NodeStatus {
    match s {
        State::Ready => NodeStatus::Idle,
        State::Running => NodeStatus::Running,
        State::Succeeded => NodeStatus::Success,
        State::Failed => NodeStatus::Failure,
    }
}

/// A project tree prepared for serving: the XML as BT.CPP's publisher would serve the project's export, and
/// which uids show each executor instance.
#[derive(Debug, Clone)]
pub struct ServedRun {
    /// The BT.CPP export with `_uid` and `_fullpath` ([`annotate`]).
    pub xml: String,
    /// For each executor instance (by index), the uids that show it: usually one; a `<SubTree>` and the
    /// subtree's root show the same instance, and so do `KeepRunningUntilFailure` and its `AlwaysSuccess`
    /// (an MDSL `wait` without duration).
    pub uids: Vec<Vec<u16>>,
}

impl ServedRun {
    /// Exports `tree` (see [`export_with`]), annotates it and matches its nodes with `exec`'s instances.
    /// Errors: the tree has no BT.CPP export, or the export and the executor's instances do not match.
    pub fn new(
        tree: &Tree,
        exec: &Executor,
        opts: &ExportOptions<'_>,
    ) -> Result<ServedRun, String> {
        let xml = export_with(tree, opts).map_err(|e| e.to_string())?;
        let annotated = annotate(&xml)?;
        let n = annotated.nodes.len();
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut tops = Vec::new();
        for (i, node) in annotated.nodes.iter().enumerate() {
            match node.parent {
                Some(p) => children[p].push(i),
                None => tops.push(i),
            }
        }
        let instances = exec.instances();
        let mut uids: Vec<Vec<u16>> = vec![Vec::new(); instances.len()];
        let root = instances.first().ok_or("the executor has no instances")?;
        if tops.len() != root.children.len() {
            return Err(format!(
                "the export's main tree has {} top nodes, the executor's root {} children",
                tops.len(),
                root.children.len()
            ));
        }
        let mut stack: Vec<(usize, usize)> = tops
            .iter()
            .zip(&root.children)
            .map(|(&x, c)| (x, c.index()))
            .collect();
        while let Some((x, inst)) = stack.pop() {
            let node = &annotated.nodes[x];
            let instance = instances
                .get(inst)
                .ok_or_else(|| format!("instance {inst} does not exist"))?;
            uids[inst].push(node.uid);
            let kids = &children[x];
            if node.tag == "SubTree" {
                // The subtree's root shows the same instance (the executor replaces the branch by it).
                for &k in kids {
                    stack.push((k, inst));
                }
                continue;
            }
            if node.tag == "KeepRunningUntilFailure"
                && matches!(instance.kind, crate::tree::NodeKind::Wait { .. })
            {
                for &k in kids {
                    stack.push((k, inst));
                }
                continue;
            }
            if kids.len() != instance.children.len() {
                return Err(format!(
                    "<{}> (uid {}) has {} children in the export, its executor instance {}",
                    node.tag,
                    node.uid,
                    kids.len(),
                    instance.children.len()
                ));
            }
            for (&k, c) in kids.iter().zip(&instance.children) {
                stack.push((k, c.index()));
            }
        }
        for u in &mut uids {
            u.sort_unstable();
        }
        Ok(ServedRun {
            xml: annotated.xml,
            uids,
        })
    }

    /// The status changes that executor events make, in order.
    pub fn changes(&self, events: &[Event]) -> Vec<(u16, NodeStatus)> {
        let mut out = Vec::new();
        for e in events {
            if let Some(us) = self.uids.get(e.instance.index()) {
                for &u in us {
                    out.push((u, bt_status(e.to)));
                }
            }
        }
        out
    }

    /// Every uid's status for the executor's current states.
    pub fn statuses(&self, exec: &Executor) -> Vec<(u16, NodeStatus)> {
        let mut out = Vec::new();
        for (i, us) in self.uids.iter().enumerate() {
            let s = bt_status(exec.instance_state(crate::exec::InstanceId(i as u32)));
            for &u in us {
                out.push((u, s));
            }
        }
        out
    }
}
