//! A blocking Groot2 client: one ZeroMQ REQ connection to a publisher, every call bounded by a timeout.
//!
//! It owns a small single-threaded tokio runtime and drives the pure-Rust `zeromq` sockets on it, so it can
//! be used from any plain thread (the [`super::Monitor`]'s, or the command line's). After a timeout or a
//! transport error the REQ socket is dropped (a REQ socket that missed its reply cannot send again): every
//! later call fails with [`ClientError::Closed`] and the caller connects again.

use super::protocol::{
    self, decode_reply, Hook, HookPosition, NodeState, NodeStatus, Reply, RequestHeader,
    RequestType, Transition, TreeId,
};
use std::collections::BTreeMap;
use std::fmt;
use std::time::Duration;
use zeromq::{Socket, SocketRecv, SocketSend, ZmqMessage};

/// Why a call failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ClientError {
    /// The address is not `HOST:PORT`.
    Address(String),
    /// No connection could be made within the timeout.
    Connect(String),
    /// No reply within the timeout.
    Timeout(RequestType),
    /// The connection broke.
    Transport(String),
    /// The connection was dropped after an earlier failure.
    Closed,
    /// The reply is malformed (or the publisher answered `error`).
    Protocol(ProtocolErrorWithType),
}

/// A protocol error and the request it answered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProtocolErrorWithType {
    /// The request.
    pub kind: RequestType,
    /// What was wrong with the reply.
    pub error: protocol::ProtocolError,
}

impl fmt::Display for ClientError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClientError::Address(a) => write!(f, "'{a}' is not HOST:PORT"),
            ClientError::Connect(e) => write!(f, "cannot connect: {e}"),
            ClientError::Timeout(k) => write!(f, "no reply to {} in time", k.name()),
            ClientError::Transport(e) => write!(f, "connection lost: {e}"),
            ClientError::Closed => write!(f, "the connection was closed after an earlier error"),
            ClientError::Protocol(p) => write!(f, "bad reply to {}: {}", p.kind.name(), p.error),
        }
    }
}

impl std::error::Error for ClientError {}

/// Splits `HOST:PORT` (a bare `PORT` means 127.0.0.1); IPv6 hosts in brackets.
pub fn parse_address(addr: &str) -> Result<(String, u16), String> {
    let a = addr.trim();
    let a = a.strip_prefix("tcp://").unwrap_or(a);
    let (host, port) = match a.rsplit_once(':') {
        Some((h, p)) => (h.trim_start_matches('[').trim_end_matches(']'), p),
        None => ("127.0.0.1", a),
    };
    let port: u16 = port
        .parse()
        .map_err(|_| format!("'{addr}' is not HOST:PORT (the port must be 0-65535)"))?;
    if host.is_empty() {
        return Err(format!("'{addr}' is not HOST:PORT (no host)"));
    }
    if host.contains(char::is_whitespace) {
        return Err(format!("'{addr}' is not HOST:PORT"));
    }
    Ok((host.to_string(), port))
}

/// The ZeroMQ endpoint for a host and port.
pub fn endpoint(host: &str, port: u16) -> String {
    if host.contains(':') {
        format!("tcp://[{host}]:{port}")
    } else {
        format!("tcp://{host}:{port}")
    }
}

/// A single-threaded runtime with timers and sockets, for the client, the monitor and the server.
pub(crate) fn runtime() -> Result<tokio::runtime::Runtime, String> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the network runtime: {e}"))
}

/// Converts a ZeroMQ message into frames.
pub(crate) fn frames_of(m: ZmqMessage) -> Vec<Vec<u8>> {
    m.into_vec().into_iter().map(|b| b.to_vec()).collect()
}

/// Converts frames into a ZeroMQ message (at least one frame).
pub(crate) fn message_of(frames: Vec<Vec<u8>>) -> ZmqMessage {
    let mut it = frames.into_iter();
    let mut m = ZmqMessage::from(it.next().unwrap_or_default());
    for f in it {
        m.push_back(f.into());
    }
    m
}

/// A connection to one publisher.
pub struct Client {
    rt: tokio::runtime::Runtime,
    socket: Option<zeromq::ReqSocket>,
    timeout: Duration,
    next_id: u32,
    host: String,
    port: u16,
    /// The tree id of the last reply.
    last_tree_id: Option<TreeId>,
}

impl fmt::Debug for Client {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Client")
            .field("host", &self.host)
            .field("port", &self.port)
            .field("connected", &self.socket.is_some())
            .finish()
    }
}

impl Client {
    /// Connects to a publisher at `HOST:PORT`, waiting at most `timeout` (also each call's timeout).
    pub fn connect(addr: &str, timeout: Duration) -> Result<Client, ClientError> {
        let (host, port) = parse_address(addr).map_err(ClientError::Address)?;
        let rt = runtime().map_err(ClientError::Connect)?;
        let mut options = zeromq::SocketOptions::default();
        options.connect_timeout(timeout);
        let mut socket = zeromq::ReqSocket::with_options(options);
        let ep = endpoint(&host, port);
        rt.block_on(async {
            match tokio::time::timeout(timeout, socket.connect(&ep)).await {
                Ok(Ok(())) => Ok(()),
                Ok(Err(e)) => Err(ClientError::Connect(format!("{ep}: {e}"))),
                Err(_) => Err(ClientError::Connect(format!(
                    "{ep}: no answer within {} ms",
                    timeout.as_millis()
                ))),
            }
        })?;
        Ok(Client {
            rt,
            socket: Some(socket),
            timeout,
            next_id: seed_id(),
            host,
            port,
            last_tree_id: None,
        })
    }

    /// The host connected to.
    pub fn host(&self) -> &str {
        &self.host
    }

    /// The port of the request socket (the publisher's PUB socket is on the next one).
    pub fn port(&self) -> u16 {
        self.port
    }

    /// The tree id the last reply carried.
    pub fn tree_id(&self) -> Option<TreeId> {
        self.last_tree_id
    }

    /// Sends one request and reads its reply, checked against the request (see [`protocol::decode_reply`]).
    pub fn request(
        &mut self,
        kind: RequestType,
        payload: Option<&[u8]>,
    ) -> Result<Reply, ClientError> {
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        let header = RequestHeader { kind, id };
        let frames = protocol::encode_request(&header, payload);
        let timeout = self.timeout;
        let Some(socket) = self.socket.as_mut() else {
            return Err(ClientError::Closed);
        };
        let got: Result<Vec<Vec<u8>>, ClientError> = self.rt.block_on(async {
            let exchange = async {
                socket
                    .send(message_of(frames))
                    .await
                    .map_err(|e| ClientError::Transport(e.to_string()))?;
                socket
                    .recv()
                    .await
                    .map(frames_of)
                    .map_err(|e| ClientError::Transport(e.to_string()))
            };
            match tokio::time::timeout(timeout, exchange).await {
                Ok(r) => r,
                Err(_) => Err(ClientError::Timeout(kind)),
            }
        });
        let frames = match got {
            Ok(f) => f,
            Err(e) => {
                self.socket = None;
                return Err(e);
            }
        };
        let refs: Vec<&[u8]> = frames.iter().map(Vec::as_slice).collect();
        let reply = decode_reply(&refs, &header)
            .map_err(|error| ClientError::Protocol(ProtocolErrorWithType { kind, error }))?;
        self.last_tree_id = Some(reply.header.tree_id);
        Ok(reply)
    }

    fn decoded<T>(
        &mut self,
        kind: RequestType,
        payload: Option<&[u8]>,
        decode: impl FnOnce(&Reply) -> Result<T, protocol::ProtocolError>,
    ) -> Result<(TreeId, T), ClientError> {
        let reply = self.request(kind, payload)?;
        let v = decode(&reply)
            .map_err(|error| ClientError::Protocol(ProtocolErrorWithType { kind, error }))?;
        Ok((reply.header.tree_id, v))
    }

    /// FULLTREE: the tree XML and the tree id.
    pub fn full_tree(&mut self) -> Result<(TreeId, String), ClientError> {
        self.decoded(RequestType::FullTree, None, |r| {
            protocol::decode_full_tree(r.payload()?)
        })
    }

    /// STATUS: every node's state.
    pub fn status(&mut self) -> Result<(TreeId, Vec<NodeState>), ClientError> {
        self.decoded(RequestType::Status, None, |r| {
            protocol::decode_status(r.payload()?)
        })
    }

    /// TOGGLE_RECORDING `start`: the publisher's clock (microseconds since the epoch) at the start.
    pub fn start_recording(&mut self) -> Result<(TreeId, u64), ClientError> {
        self.decoded(RequestType::ToggleRecording, Some(b"start"), |r| {
            protocol::decode_recording_start(r.payload()?)
        })
    }

    /// TOGGLE_RECORDING `stop`.
    pub fn stop_recording(&mut self) -> Result<TreeId, ClientError> {
        self.decoded(RequestType::ToggleRecording, Some(b"stop"), |_| Ok(()))
            .map(|(t, ())| t)
    }

    /// GET_TRANSITIONS: what was recorded since the last call.
    pub fn transitions(&mut self) -> Result<(TreeId, Vec<Transition>), ClientError> {
        self.decoded(RequestType::GetTransitions, None, |r| {
            protocol::decode_transitions(r.payload()?)
        })
    }

    /// BLACKBOARD: the named blackboards' entries.
    pub fn blackboards(
        &mut self,
        names: &[String],
    ) -> Result<(TreeId, BTreeMap<String, protocol::BlackboardTable>), ClientError> {
        let list = names.join(";");
        self.decoded(RequestType::Blackboard, Some(list.as_bytes()), |r| {
            protocol::decode_blackboards(r.payload()?)
        })
    }

    /// HOOK_INSERT: insert or update hooks.
    pub fn insert_hooks(&mut self, hooks: &[Hook]) -> Result<TreeId, ClientError> {
        let json = serde_json::Value::Array(hooks.iter().map(Hook::to_json).collect()).to_string();
        self.decoded(RequestType::HookInsert, Some(json.as_bytes()), |_| Ok(()))
            .map(|(t, ())| t)
    }

    /// HOOK_REMOVE.
    pub fn remove_hook(&mut self, uid: u16, position: HookPosition) -> Result<TreeId, ClientError> {
        let p = protocol::hook_remove_payload(uid, position);
        self.decoded(RequestType::HookRemove, Some(&p), |_| Ok(()))
            .map(|(t, ())| t)
    }

    /// BREAKPOINT_UNLOCK: let the node at a breakpoint go on (`result` SUCCESS / FAILURE replaces its
    /// tick; anything else ticks it).
    pub fn unlock_breakpoint(
        &mut self,
        uid: u16,
        position: HookPosition,
        result: NodeStatus,
        remove: bool,
    ) -> Result<TreeId, ClientError> {
        let p = protocol::breakpoint_unlock_payload(uid, position, result, remove);
        self.decoded(RequestType::BreakpointUnlock, Some(&p), |_| Ok(()))
            .map(|(t, ())| t)
    }

    /// HOOKS_DUMP: the hooks in place.
    pub fn hooks(&mut self) -> Result<(TreeId, Vec<Hook>), ClientError> {
        self.decoded(RequestType::HooksDump, None, |r| {
            protocol::decode_hooks(r.payload()?)
        })
    }

    /// REMOVE_ALL_HOOKS.
    pub fn remove_all_hooks(&mut self) -> Result<TreeId, ClientError> {
        self.decoded(RequestType::RemoveAllHooks, None, |_| Ok(()))
            .map(|(t, ())| t)
    }

    /// DISABLE_ALL_HOOKS.
    pub fn disable_all_hooks(&mut self) -> Result<TreeId, ClientError> {
        self.decoded(RequestType::DisableAllHooks, None, |_| Ok(()))
            .map(|(t, ())| t)
    }
}

/// A starting request id that differs between processes (the value does not matter to the publisher).
fn seed_id() -> u32 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    t ^ std::process::id().rotate_left(16)
}

/// A subscription to a publisher's PUB socket (port + 1), where BREAKPOINT_REACHED notifications arrive.
pub struct Notifications {
    rt: tokio::runtime::Runtime,
    socket: zeromq::SubSocket,
}

impl Notifications {
    /// Subscribes to everything the publisher at `host:port` sends.
    pub fn connect(host: &str, port: u16, timeout: Duration) -> Result<Notifications, ClientError> {
        let rt = runtime().map_err(ClientError::Connect)?;
        let mut options = zeromq::SocketOptions::default();
        options.connect_timeout(timeout);
        let mut socket = zeromq::SubSocket::with_options(options);
        let ep = endpoint(host, port);
        rt.block_on(async {
            match tokio::time::timeout(timeout, socket.connect(&ep)).await {
                Ok(Ok(())) => socket
                    .subscribe("")
                    .await
                    .map_err(|e| ClientError::Connect(format!("{ep}: {e}"))),
                Ok(Err(e)) => Err(ClientError::Connect(format!("{ep}: {e}"))),
                Err(_) => Err(ClientError::Connect(format!("{ep}: no answer in time"))),
            }
        })?;
        Ok(Notifications { rt, socket })
    }

    /// The uids of the breakpoints reached since the last call (waiting at most `wait` for the first).
    pub fn breakpoints_reached(&mut self, wait: Duration) -> Result<Vec<u16>, ClientError> {
        let mut out = Vec::new();
        let socket = &mut self.socket;
        self.rt.block_on(async {
            let mut wait = wait;
            loop {
                match tokio::time::timeout(wait, socket.recv()).await {
                    Err(_) => return Ok(()),
                    Ok(Err(e)) => return Err(ClientError::Transport(e.to_string())),
                    Ok(Ok(m)) => {
                        let frames = frames_of(m);
                        let refs: Vec<&[u8]> = frames.iter().map(Vec::as_slice).collect();
                        let uid = protocol::decode_breakpoint_reached(&refs).map_err(|error| {
                            ClientError::Protocol(ProtocolErrorWithType {
                                kind: RequestType::BreakpointReached,
                                error,
                            })
                        })?;
                        out.push(uid);
                        wait = Duration::from_millis(1);
                    }
                }
            }
        })?;
        Ok(out)
    }
}
