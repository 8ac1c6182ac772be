//! [`Monitor`]: watches a Groot2 publisher from a background thread; the UI polls it each frame and never
//! blocks.
//!
//! The thread connects, reads the tree (FULLTREE), the statuses (STATUS), turns recording on (TOGGLE_RECORDING
//! `start`) and then polls GET_TRANSITIONS every [`MonitorOptions::poll_interval`]; a publisher that refuses
//! recording is polled with STATUS instead (changes between two polls are then missed). When a reply carries
//! another tree id (the process restarted or swapped its tree) or the connection breaks, it starts over by
//! itself after [`MonitorOptions::reconnect_delay`]. Blackboards are read every
//! [`MonitorOptions::blackboard_interval`]; breakpoints are set and released through hooks, and reached
//! breakpoints arrive on the publisher's PUB socket.

use super::client::{parse_address, Client, ClientError, Notifications};
use super::protocol::{BlackboardTable, Hook, HookPosition, NodeStatus, TreeId};
use super::tree::{importable_xml, parse_served_tree, ServedTree};
use crate::tree::Tree;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The address a Groot2 publisher listens on unless told otherwise.
pub const DEFAULT_ADDRESS: &str = "127.0.0.1:1667";

/// BT.CPP's publisher keeps at most this many transitions between two GET_TRANSITIONS; a batch this large
/// means some were probably dropped.
pub const PUBLISHER_TRANSITION_BUFFER: usize = 1000;

/// How the monitor polls.
#[derive(Debug, Clone)]
pub struct MonitorOptions {
    /// Time between two polls of the transitions (or statuses).
    pub poll_interval: Duration,
    /// How long to wait for a connection or a reply.
    pub request_timeout: Duration,
    /// How long to wait before connecting again after a failure.
    pub reconnect_delay: Duration,
    /// How often to read the blackboards; `None` never.
    pub blackboard_interval: Option<Duration>,
    /// Try recording mode (GET_TRANSITIONS); `false` polls STATUS only.
    pub use_recording: bool,
}

impl Default for MonitorOptions {
    fn default() -> Self {
        MonitorOptions {
            poll_interval: Duration::from_millis(20),
            request_timeout: Duration::from_millis(1500),
            reconnect_delay: Duration::from_millis(500),
            blackboard_interval: Some(Duration::from_millis(500)),
            use_recording: true,
        }
    }
}

/// Where the monitor stands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConnectionState {
    /// Trying to connect (first attempt, or again after `last_error`).
    Connecting {
        /// Why the previous connection ended, if there was one.
        last_error: Option<String>,
    },
    /// Connected and reading the tree.
    Connected {
        /// Whether transitions come from recording mode (every change) or from STATUS polling.
        recording: bool,
    },
}

/// The tree being watched, as read from FULLTREE.
#[derive(Debug, Clone)]
pub struct WatchedTree {
    /// The publisher's id of the tree.
    pub tree_id: TreeId,
    /// The tree as served: XML, nodes by uid, paths.
    pub served: ServedTree,
    /// The project's tree read from it by [`crate::format::btcpp::import`], or why it cannot be read (a
    /// node with no MDSL equivalent, say).
    pub project: Result<Tree, String>,
    /// Which connection this is (1 for the first, +1 for every reconnection or new tree).
    pub session: u32,
}

/// One status change seen by the monitor.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObservedTransition {
    /// The connection it came from ([`WatchedTree::session`]).
    pub session: u32,
    /// Microseconds since the session's recording started (recording mode) or since its first STATUS
    /// poll (polling mode).
    pub time_us: u64,
    /// The session's start on the publisher's clock (microseconds since the epoch; in polling mode the
    /// monitor's own clock).
    pub session_start_us: u64,
    /// The node.
    pub uid: u16,
    /// Its path ([`super::NodeInfo::path`]).
    pub path: String,
    /// Its status before.
    pub from: NodeStatus,
    /// Its status after.
    pub to: NodeStatus,
}

/// Everything the UI reads, guarded by one lock.
#[derive(Default)]
struct Shared {
    state: Option<ConnectionState>,
    tree: Option<Arc<WatchedTree>>,
    statuses: BTreeMap<u16, NodeStatus>,
    transitions: Vec<ObservedTransition>,
    blackboards: BTreeMap<String, BlackboardTable>,
    errors: Vec<String>,
    hooks: Vec<Hook>,
    reached: BTreeSet<u16>,
    hooks_supported: Option<bool>,
}

/// What the UI asks the thread to do.
enum Command {
    SetBreakpoint(u16),
    RemoveBreakpoint(u16),
    Release(u16, NodeStatus),
    BlackboardNames(Option<Vec<String>>),
}

/// A background connection to one Groot2 publisher. Dropping it stops the thread (within about one
/// request timeout).
pub struct Monitor {
    shared: Arc<Mutex<Shared>>,
    commands: mpsc::Sender<Command>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    address: String,
}

impl std::fmt::Debug for Monitor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Monitor")
            .field("address", &self.address)
            .finish()
    }
}

impl Monitor {
    /// Starts watching `HOST:PORT` (see [`DEFAULT_ADDRESS`]). Errors only when the address is not
    /// `HOST:PORT` or the thread cannot start; an unreachable publisher shows in [`Monitor::state`].
    pub fn start(address: &str, options: MonitorOptions) -> Result<Monitor, String> {
        parse_address(address)?;
        let shared = Arc::new(Mutex::new(Shared {
            state: Some(ConnectionState::Connecting { last_error: None }),
            ..Default::default()
        }));
        let (tx, rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let shared = shared.clone();
            let stop = stop.clone();
            let address = address.to_string();
            std::thread::Builder::new()
                .name("groot2-monitor".into())
                .spawn(move || Worker::new(address, options, shared, rx, stop).run())
                .map_err(|e| format!("cannot start the monitor thread: {e}"))?
        };
        Ok(Monitor {
            shared,
            commands: tx,
            stop,
            thread: Some(thread),
            address: address.to_string(),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Shared> {
        self.shared.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The address watched.
    pub fn address(&self) -> &str {
        &self.address
    }

    /// Whether it is connected, and if not why the last connection ended.
    pub fn state(&self) -> ConnectionState {
        self.lock()
            .state
            .clone()
            .unwrap_or(ConnectionState::Connecting { last_error: None })
    }

    /// The tree being watched (the last one read, also while reconnecting).
    pub fn tree(&self) -> Option<Arc<WatchedTree>> {
        self.lock().tree.clone()
    }

    /// The current status of every node by uid.
    pub fn statuses(&self) -> BTreeMap<u16, NodeStatus> {
        self.lock().statuses.clone()
    }

    /// The transitions seen since the last call, oldest first.
    pub fn take_transitions(&self) -> Vec<ObservedTransition> {
        std::mem::take(&mut self.lock().transitions)
    }

    /// The blackboards last read: name -> key -> value.
    pub fn blackboards(&self) -> BTreeMap<String, BlackboardTable> {
        self.lock().blackboards.clone()
    }

    /// Errors and warnings since the last call (a lost connection, dropped transitions, a refused hook).
    pub fn take_errors(&self) -> Vec<String> {
        std::mem::take(&mut self.lock().errors)
    }

    /// The hooks the publisher reports (HOOKS_DUMP after each change).
    pub fn hooks(&self) -> Vec<Hook> {
        self.lock().hooks.clone()
    }

    /// The nodes waiting at a breakpoint (reported by the publisher, until released).
    pub fn breakpoints_reached(&self) -> BTreeSet<u16> {
        self.lock().reached.clone()
    }

    /// Whether the publisher accepted a hook (`None` before any was tried).
    pub fn hooks_supported(&self) -> Option<bool> {
        self.lock().hooks_supported
    }

    /// Sets a breakpoint before `uid`'s tick.
    pub fn set_breakpoint(&self, uid: u16) {
        let _ = self.commands.send(Command::SetBreakpoint(uid));
    }

    /// Removes the breakpoint at `uid` (a node waiting there goes on).
    pub fn remove_breakpoint(&self, uid: u16) {
        let _ = self.commands.send(Command::RemoveBreakpoint(uid));
    }

    /// Releases the node waiting at `uid`: `result` SUCCESS or FAILURE skips its tick with that result,
    /// anything else ticks it as usual. The breakpoint stays.
    pub fn release_breakpoint(&self, uid: u16, result: NodeStatus) {
        let _ = self.commands.send(Command::Release(uid, result));
    }

    /// Which blackboards to read (`None`: every subtree instance's, the default).
    pub fn set_blackboard_names(&self, names: Option<Vec<String>>) {
        let _ = self.commands.send(Command::BlackboardNames(names));
    }

    /// Stops the thread and waits for it (at most about one request timeout); what it had seen stays
    /// readable.
    pub fn stop(&mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Monitor {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Why a session ended.
enum End {
    Stop,
    Error(String),
    NewTree,
}

impl From<ClientError> for End {
    fn from(e: ClientError) -> End {
        End::Error(e.to_string())
    }
}

struct Worker {
    address: String,
    options: MonitorOptions,
    shared: Arc<Mutex<Shared>>,
    commands: mpsc::Receiver<Command>,
    stop: Arc<AtomicBool>,
    session: u32,
    blackboard_names: Option<Vec<String>>,
}

fn now_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

impl Worker {
    fn new(
        address: String,
        options: MonitorOptions,
        shared: Arc<Mutex<Shared>>,
        commands: mpsc::Receiver<Command>,
        stop: Arc<AtomicBool>,
    ) -> Worker {
        Worker {
            address,
            options,
            shared,
            commands,
            stop,
            session: 0,
            blackboard_names: None,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Shared> {
        self.shared.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    /// Sleeps in small steps so a stop request is seen quickly.
    fn pause(&self, d: Duration) {
        let end = Instant::now() + d;
        while !self.stopped() {
            let now = Instant::now();
            if now >= end {
                break;
            }
            std::thread::sleep((end - now).min(Duration::from_millis(10)));
        }
    }

    fn run(mut self) {
        let mut last_error: Option<String> = None;
        while !self.stopped() {
            self.lock().state = Some(ConnectionState::Connecting {
                last_error: last_error.clone(),
            });
            match self.session_once() {
                End::Stop => break,
                End::NewTree => {
                    last_error = Some("the publisher serves a new tree".into());
                    self.lock()
                        .errors
                        .push("the publisher serves a new tree: reading it again".into());
                }
                End::Error(e) => {
                    if last_error.as_deref() != Some(e.as_str()) {
                        self.lock().errors.push(e.clone());
                    }
                    last_error = Some(e);
                    self.pause(self.options.reconnect_delay);
                }
            }
        }
    }

    fn session_once(&mut self) -> End {
        let timeout = self.options.request_timeout;
        let mut client = match Client::connect(&self.address, timeout) {
            Ok(c) => c,
            Err(e) => return End::Error(e.to_string()),
        };
        let (tree_id, xml) = match client.full_tree() {
            Ok(t) => t,
            Err(e) => return e.into(),
        };
        let served = match parse_served_tree(&xml) {
            Ok(s) => s,
            Err(e) => return End::Error(format!("the served tree cannot be read: {e}")),
        };
        let project = importable_xml(&xml)
            .and_then(|x| crate::format::btcpp::import(&x).map_err(|e| e.to_string()));
        self.session += 1;
        let session = self.session;
        let watched = Arc::new(WatchedTree {
            tree_id,
            served,
            project,
            session,
        });
        let (_, states) = match client.status() {
            Ok(s) => s,
            Err(e) => return e.into(),
        };
        let mut current: BTreeMap<u16, NodeStatus> =
            states.iter().map(|s| (s.uid, s.status)).collect();
        let mut recording_start = None;
        if self.options.use_recording {
            match client.start_recording() {
                Ok((id, start)) if id == tree_id => recording_start = Some(start),
                Ok(_) => return End::NewTree,
                Err(ClientError::Protocol(p)) => {
                    self.lock().errors.push(format!(
                        "recording is not supported ({}); polling statuses instead, short changes will be missed",
                        p.error
                    ));
                }
                Err(e) => return e.into(),
            }
        }
        let recording = recording_start.is_some();
        let session_start_us = recording_start.unwrap_or_else(now_us);
        let poll_start = Instant::now();
        {
            let mut s = self.lock();
            s.tree = Some(watched.clone());
            s.statuses = current.clone();
            s.blackboards.clear();
            s.hooks.clear();
            s.reached.clear();
            s.state = Some(ConnectionState::Connected { recording });
        }
        // The PUB socket is optional (breakpoint notifications only): a short wait, so the recording buffer
        // of a publisher without one does not overflow meanwhile.
        let mut notifications = Notifications::connect(
            client.host(),
            client.port().wrapping_add(1),
            timeout.min(Duration::from_millis(300)),
        )
        .ok();
        let mut last_blackboard: Option<Instant> = None;
        let mut last_error_shown = false;
        loop {
            if self.stopped() {
                // Leave the publisher as Groot2 does: without hooks, not recording.
                if self.lock().hooks_supported == Some(true) {
                    let _ = client.remove_all_hooks();
                }
                if recording {
                    let _ = client.stop_recording();
                }
                return End::Stop;
            }
            let cycle = Instant::now();
            // Commands from the UI.
            while let Ok(cmd) = self.commands.try_recv() {
                if let Err(e) = self.command(&mut client, cmd, tree_id) {
                    return e;
                }
            }
            // Transitions.
            let mut seen = Vec::new();
            let mut resync: Option<BTreeMap<u16, NodeStatus>> = None;
            if recording {
                let (id, ts) = match client.transitions() {
                    Ok(t) => t,
                    Err(e) => return e.into(),
                };
                if id != tree_id {
                    return End::NewTree;
                }
                let overflow = ts.len() >= PUBLISHER_TRANSITION_BUFFER;
                if overflow {
                    self.lock().errors.push(format!(
                        "{} transitions in one poll: the publisher keeps at most {PUBLISHER_TRANSITION_BUFFER}, some were probably dropped; statuses read again",
                        ts.len()
                    ));
                }
                for t in ts {
                    let from = current.insert(t.uid, t.status).unwrap_or_default();
                    seen.push(ObservedTransition {
                        session,
                        time_us: t.time_us,
                        session_start_us,
                        uid: t.uid,
                        path: watched.served.path_of(t.uid),
                        from,
                        to: t.status,
                    });
                }
                if overflow {
                    // What was dropped left the tracked statuses behind: take the publisher's.
                    match client.status() {
                        Ok((id, states)) if id == tree_id => {
                            let r: BTreeMap<u16, NodeStatus> =
                                states.iter().map(|s| (s.uid, s.status)).collect();
                            current = r.clone();
                            resync = Some(r);
                        }
                        Ok(_) => return End::NewTree,
                        Err(e) => return e.into(),
                    }
                }
            } else {
                let (id, states) = match client.status() {
                    Ok(s) => s,
                    Err(e) => return e.into(),
                };
                if id != tree_id {
                    return End::NewTree;
                }
                let time_us = poll_start.elapsed().as_micros() as u64;
                for s in states {
                    let from = current.insert(s.uid, s.status).unwrap_or_default();
                    if from != s.status {
                        seen.push(ObservedTransition {
                            session,
                            time_us,
                            session_start_us,
                            uid: s.uid,
                            path: watched.served.path_of(s.uid),
                            from,
                            to: s.status,
                        });
                    }
                }
            }
            // Blackboards.
            let bb_due = match (self.options.blackboard_interval, last_blackboard) {
                (None, _) => false,
                (Some(_), None) => true,
                (Some(i), Some(t)) => t.elapsed() >= i,
            };
            let mut boards = None;
            if bb_due {
                last_blackboard = Some(Instant::now());
                let names = self
                    .blackboard_names
                    .clone()
                    .unwrap_or_else(|| watched.served.blackboards.clone());
                match client.blackboards(&names) {
                    Ok((id, b)) if id == tree_id => {
                        boards = Some(b);
                        last_error_shown = false;
                    }
                    Ok(_) => return End::NewTree,
                    Err(ClientError::Protocol(p)) => {
                        if !last_error_shown {
                            self.lock()
                                .errors
                                .push(format!("blackboards cannot be read: {}", p.error));
                            last_error_shown = true;
                        }
                    }
                    Err(e) => return e.into(),
                }
            }
            // Breakpoints reached.
            let reached = match notifications.as_mut() {
                Some(n) => match n.breakpoints_reached(Duration::from_millis(1)) {
                    Ok(r) => r,
                    Err(e) => {
                        self.lock()
                            .errors
                            .push(format!("breakpoint notifications: {e}"));
                        notifications = None;
                        Vec::new()
                    }
                },
                None => Vec::new(),
            };
            {
                let mut s = self.lock();
                for t in &seen {
                    s.statuses.insert(t.uid, t.to);
                }
                if let Some(r) = &resync {
                    s.statuses = r.clone();
                }
                s.transitions.extend(seen);
                if let Some(b) = boards {
                    s.blackboards = b;
                }
                s.reached.extend(reached);
            }
            let spent = cycle.elapsed();
            if spent < self.options.poll_interval {
                self.pause(self.options.poll_interval - spent);
            }
        }
    }

    fn command(&mut self, client: &mut Client, cmd: Command, tree_id: TreeId) -> Result<(), End> {
        let result = match cmd {
            Command::BlackboardNames(n) => {
                self.blackboard_names = n;
                return Ok(());
            }
            Command::SetBreakpoint(uid) => client.insert_hooks(&[Hook::breakpoint(uid)]),
            Command::RemoveBreakpoint(uid) => {
                self.lock().reached.remove(&uid);
                client.remove_hook(uid, HookPosition::Pre)
            }
            Command::Release(uid, result) => {
                self.lock().reached.remove(&uid);
                client.unlock_breakpoint(uid, HookPosition::Pre, result, false)
            }
        };
        match result {
            Ok(id) if id != tree_id => return Err(End::NewTree),
            Ok(_) => self.lock().hooks_supported = Some(true),
            Err(ClientError::Protocol(p)) => {
                let mut s = self.lock();
                s.errors.push(format!("the publisher refused: {}", p.error));
                if s.hooks_supported.is_none() {
                    s.hooks_supported = Some(false);
                }
            }
            Err(e) => return Err(e.into()),
        }
        match client.hooks() {
            Ok((_, hooks)) => self.lock().hooks = hooks,
            Err(ClientError::Protocol(_)) => {}
            Err(e) => return Err(e.into()),
        }
        Ok(())
    }
}
