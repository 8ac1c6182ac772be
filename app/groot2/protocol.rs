//! The Groot2 wire protocol of BehaviorTree.CPP 4 (`loggers/groot2_protocol.h` and
//! `groot2_publisher.cpp`): request and reply headers, the payload of each request type, and their decoding.
//!
//! No I/O here: messages are lists of frames (byte strings). Every decoder checks lengths and values before
//! reading and answers a [`ProtocolError`] for anything malformed, truncated or unknown; none panics.
//!
//! A request is one header frame `<u8 protocol = 2><u8 type><u32 LE unique id>` (6 bytes), plus one payload
//! frame for the types that take one. A reply is a 22-byte header frame (the request header echoed, with the
//! 16-byte id of the served tree after it), then the payload frame when the type has one. A request the
//! publisher refuses gets two frames instead: `error` and the reason.

use std::collections::BTreeMap;
use std::fmt;

/// The protocol version BehaviorTree.CPP 4 speaks (`kProtocolID`).
pub const PROTOCOL_ID: u8 = 2;
/// Length of a request header frame.
pub const REQUEST_HEADER_LEN: usize = 6;
/// Length of a reply header frame: the request header and the 16-byte tree id.
pub const REPLY_HEADER_LEN: usize = 22;
/// Bytes per node in a STATUS reply: u16 LE uid, u8 status.
pub const STATUS_RECORD_LEN: usize = 3;
/// Bytes per transition in a GET_TRANSITIONS reply: 6-byte LE microseconds, u16 LE uid, u8 status.
pub const TRANSITION_RECORD_LEN: usize = 9;
/// The largest time a transition record can carry (48 bits of microseconds, about 8.9 years).
pub const MAX_TRANSITION_TIME_US: u64 = (1 << 48) - 1;

/// The 16-byte identity of the tree a publisher serves; a new one means the process restarted or swapped
/// its tree.
pub type TreeId = [u8; 16];

/// What a request asks for (`BT::Monitor::RequestType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RequestType {
    /// `T`: the whole tree as XML, with `_uid` and `_fullpath` attributes.
    FullTree,
    /// `S`: the status of every node.
    Status,
    /// `B`: the contents of the named blackboards (payload: names separated by `;`), as MessagePack.
    Blackboard,
    /// `I`: insert (or update) a hook, a breakpoint or a replacement of a node's result (payload: JSON).
    HookInsert,
    /// `R`: remove a hook (payload: JSON `{"uid", "position"}`).
    HookRemove,
    /// `N`: sent by the publisher on its PUB socket when a breakpoint is reached (payload: the uid).
    BreakpointReached,
    /// `U`: release a breakpoint (payload: JSON `{"uid", "desired_status", "position", "remove_when_done"}`).
    BreakpointUnlock,
    /// `D`: the hooks as a JSON array.
    HooksDump,
    /// `A`: remove every hook (Groot2 sends it before disconnecting).
    RemoveAllHooks,
    /// `X`: disable every hook.
    DisableAllHooks,
    /// `r`: start (payload `start`, reply: the start time in microseconds) or stop (`stop`) recording.
    ToggleRecording,
    /// `t`: the transitions recorded since the last such request.
    GetTransitions,
}

impl RequestType {
    /// Every request type, in the header's order.
    pub const ALL: [RequestType; 12] = [
        RequestType::FullTree,
        RequestType::Status,
        RequestType::Blackboard,
        RequestType::HookInsert,
        RequestType::HookRemove,
        RequestType::BreakpointReached,
        RequestType::BreakpointUnlock,
        RequestType::HooksDump,
        RequestType::RemoveAllHooks,
        RequestType::DisableAllHooks,
        RequestType::ToggleRecording,
        RequestType::GetTransitions,
    ];

    /// The byte on the wire.
    pub fn byte(self) -> u8 {
        match self {
            RequestType::FullTree => b'T',
            RequestType::Status => b'S',
            RequestType::Blackboard => b'B',
            RequestType::HookInsert => b'I',
            RequestType::HookRemove => b'R',
            RequestType::BreakpointReached => b'N',
            RequestType::BreakpointUnlock => b'U',
            RequestType::HooksDump => b'D',
            RequestType::RemoveAllHooks => b'A',
            RequestType::DisableAllHooks => b'X',
            RequestType::ToggleRecording => b'r',
            RequestType::GetTransitions => b't',
        }
    }

    /// The type a byte stands for, if any.
    pub fn from_byte(b: u8) -> Option<RequestType> {
        RequestType::ALL.iter().copied().find(|t| t.byte() == b)
    }

    /// BT.CPP's name for it (`ToString(RequestType)`).
    pub fn name(self) -> &'static str {
        match self {
            RequestType::FullTree => "full_tree",
            RequestType::Status => "status",
            RequestType::Blackboard => "blackboard",
            RequestType::HookInsert => "hook_insert",
            RequestType::HookRemove => "hook_remove",
            RequestType::BreakpointReached => "breakpoint_reached",
            RequestType::BreakpointUnlock => "breakpoint_unlock",
            RequestType::HooksDump => "hooks_dump",
            RequestType::RemoveAllHooks => "hooks_remove_all",
            RequestType::DisableAllHooks => "disable_hooks",
            RequestType::ToggleRecording => "toggle_recording",
            RequestType::GetTransitions => "get_transitions",
        }
    }

    /// Whether the request carries a payload frame (the publisher refuses it otherwise).
    pub fn takes_payload(self) -> bool {
        matches!(
            self,
            RequestType::Blackboard
                | RequestType::HookInsert
                | RequestType::HookRemove
                | RequestType::BreakpointUnlock
                | RequestType::ToggleRecording
        )
    }
}

/// A node's status as BT.CPP numbers it (`BT::NodeStatus`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub enum NodeStatus {
    /// 0: not ticked yet, or halted/reset.
    #[default]
    Idle,
    /// 1
    Running,
    /// 2
    Success,
    /// 3
    Failure,
    /// 4: not ticked because of a precondition.
    Skipped,
}

impl NodeStatus {
    /// The number BT.CPP uses.
    pub fn byte(self) -> u8 {
        match self {
            NodeStatus::Idle => 0,
            NodeStatus::Running => 1,
            NodeStatus::Success => 2,
            NodeStatus::Failure => 3,
            NodeStatus::Skipped => 4,
        }
    }

    /// The status a number stands for (0-4), if any.
    pub fn from_byte(b: u8) -> Option<NodeStatus> {
        Some(match b {
            0 => NodeStatus::Idle,
            1 => NodeStatus::Running,
            2 => NodeStatus::Success,
            3 => NodeStatus::Failure,
            4 => NodeStatus::Skipped,
            _ => return None,
        })
    }

    /// BT.CPP's name: `IDLE`, `RUNNING`, `SUCCESS`, `FAILURE`, `SKIPPED`.
    pub fn name(self) -> &'static str {
        match self {
            NodeStatus::Idle => "IDLE",
            NodeStatus::Running => "RUNNING",
            NodeStatus::Success => "SUCCESS",
            NodeStatus::Failure => "FAILURE",
            NodeStatus::Skipped => "SKIPPED",
        }
    }

    /// Reads BT.CPP's name (upper case, as `toStr` writes it).
    pub fn parse(name: &str) -> Option<NodeStatus> {
        [
            NodeStatus::Idle,
            NodeStatus::Running,
            NodeStatus::Success,
            NodeStatus::Failure,
            NodeStatus::Skipped,
        ]
        .into_iter()
        .find(|s| s.name() == name)
    }
}

impl fmt::Display for NodeStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What is wrong with a message. Every decoder here answers one of these instead of panicking.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ProtocolError {
    /// The publisher answered `error` with this reason.
    Server(String),
    /// A message without frames.
    NoFrames,
    /// A header frame of the wrong length.
    HeaderLength {
        /// What the frame should have been: `"request"` or `"reply"`.
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// A header with a protocol byte other than 2.
    Protocol(u8),
    /// A type byte that names no request type.
    UnknownType(u8),
    /// A reply whose type or id is not the request's.
    Mismatch {
        /// The request's type and id.
        sent: (u8, u32),
        /// The reply's.
        got: (u8, u32),
    },
    /// A payload frame missing where the type needs one.
    MissingPayload(RequestType),
    /// More frames than the message type has.
    ExtraFrames {
        /// The type of the message.
        kind: RequestType,
        /// How many frames it had.
        frames: usize,
    },
    /// A payload whose length is not a whole number of records.
    PayloadLength {
        /// The type of the reply.
        kind: RequestType,
        /// The record length.
        record: usize,
        /// The payload length.
        got: usize,
    },
    /// A status or transition byte that is not a BT.CPP status.
    UnknownStatus {
        /// The node.
        uid: u16,
        /// The byte.
        value: u8,
    },
    /// A payload that should be text and is not UTF-8, or not the text expected.
    Payload {
        /// The type of the message.
        kind: RequestType,
        /// What is wrong.
        why: String,
    },
}

impl fmt::Display for ProtocolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProtocolError::Server(m) => write!(f, "the publisher answered with an error: {m}"),
            ProtocolError::NoFrames => write!(f, "empty message (no frames)"),
            ProtocolError::HeaderLength {
                what,
                expected,
                got,
            } => write!(
                f,
                "{what} header is {got} bytes long, expected {expected}"
            ),
            ProtocolError::Protocol(p) => {
                write!(f, "protocol byte is {p}, expected {PROTOCOL_ID}")
            }
            ProtocolError::UnknownType(t) => write!(f, "unknown request type byte 0x{t:02x}"),
            ProtocolError::Mismatch { sent, got } => write!(
                f,
                "reply does not answer the request: sent type 0x{:02x} id {}, got type 0x{:02x} id {}",
                sent.0, sent.1, got.0, got.1
            ),
            ProtocolError::MissingPayload(k) => {
                write!(f, "{} message without its payload frame", k.name())
            }
            ProtocolError::ExtraFrames { kind, frames } => {
                write!(f, "{} message with {frames} frames", kind.name())
            }
            ProtocolError::PayloadLength { kind, record, got } => write!(
                f,
                "{} payload of {got} bytes is not a whole number of {record}-byte records",
                kind.name()
            ),
            ProtocolError::UnknownStatus { uid, value } => {
                write!(f, "node {uid} has unknown status value {value}")
            }
            ProtocolError::Payload { kind, why } => write!(f, "{} payload: {why}", kind.name()),
        }
    }
}

impl std::error::Error for ProtocolError {}

/// The header of a request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RequestHeader {
    /// What is asked.
    pub kind: RequestType,
    /// A number the reply must echo.
    pub id: u32,
}

impl RequestHeader {
    /// The 6-byte frame.
    pub fn encode(&self) -> [u8; REQUEST_HEADER_LEN] {
        let mut b = [0u8; REQUEST_HEADER_LEN];
        b[0] = PROTOCOL_ID;
        b[1] = self.kind.byte();
        b[2..6].copy_from_slice(&self.id.to_le_bytes());
        b
    }

    /// Reads a 6-byte request header frame.
    pub fn decode(frame: &[u8]) -> Result<RequestHeader, ProtocolError> {
        if frame.len() != REQUEST_HEADER_LEN {
            return Err(ProtocolError::HeaderLength {
                what: "request",
                expected: REQUEST_HEADER_LEN,
                got: frame.len(),
            });
        }
        if frame[0] != PROTOCOL_ID {
            return Err(ProtocolError::Protocol(frame[0]));
        }
        let kind = RequestType::from_byte(frame[1]).ok_or(ProtocolError::UnknownType(frame[1]))?;
        Ok(RequestHeader {
            kind,
            id: u32::from_le_bytes([frame[2], frame[3], frame[4], frame[5]]),
        })
    }
}

/// The header of a reply: the request's header echoed and the served tree's id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplyHeader {
    /// The request answered.
    pub request: RequestHeader,
    /// The id of the tree being served.
    pub tree_id: TreeId,
}

impl ReplyHeader {
    /// The 22-byte frame.
    pub fn encode(&self) -> [u8; REPLY_HEADER_LEN] {
        let mut b = [0u8; REPLY_HEADER_LEN];
        b[..REQUEST_HEADER_LEN].copy_from_slice(&self.request.encode());
        b[REQUEST_HEADER_LEN..].copy_from_slice(&self.tree_id);
        b
    }

    /// Reads a 22-byte reply header frame (without comparing it with a request).
    pub fn decode(frame: &[u8]) -> Result<ReplyHeader, ProtocolError> {
        if frame.len() != REPLY_HEADER_LEN {
            return Err(ProtocolError::HeaderLength {
                what: "reply",
                expected: REPLY_HEADER_LEN,
                got: frame.len(),
            });
        }
        let request = RequestHeader::decode(&frame[..REQUEST_HEADER_LEN])?;
        let mut tree_id = [0u8; 16];
        tree_id.copy_from_slice(&frame[REQUEST_HEADER_LEN..]);
        Ok(ReplyHeader { request, tree_id })
    }
}

/// A request as a server reads it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// The header.
    pub header: RequestHeader,
    /// The payload frame, for the types that take one.
    pub payload: Option<Vec<u8>>,
}

/// The frames of a request.
pub fn encode_request(header: &RequestHeader, payload: Option<&[u8]>) -> Vec<Vec<u8>> {
    let mut frames = vec![header.encode().to_vec()];
    if let Some(p) = payload {
        frames.push(p.to_vec());
    }
    frames
}

/// Reads a request's frames as the publisher does: a 6-byte header, then a payload frame exactly for the
/// types that take one.
pub fn decode_request(frames: &[&[u8]]) -> Result<Request, ProtocolError> {
    let first = frames.first().ok_or(ProtocolError::NoFrames)?;
    let header = RequestHeader::decode(first)?;
    let kind = header.kind;
    if kind.takes_payload() {
        match frames.len() {
            1 => Err(ProtocolError::MissingPayload(kind)),
            2 => Ok(Request {
                header,
                payload: Some(frames[1].to_vec()),
            }),
            n => Err(ProtocolError::ExtraFrames { kind, frames: n }),
        }
    } else if frames.len() > 1 {
        Err(ProtocolError::ExtraFrames {
            kind,
            frames: frames.len(),
        })
    } else {
        Ok(Request {
            header,
            payload: None,
        })
    }
}

/// A reply checked against its request: its header and the payload frame, if any.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// The header (type and id equal to the request's).
    pub header: ReplyHeader,
    /// The payload frame.
    pub payload: Option<Vec<u8>>,
}

impl Reply {
    /// The payload, or an error naming the type when there is none.
    pub fn payload(&self) -> Result<&[u8], ProtocolError> {
        self.payload
            .as_deref()
            .ok_or(ProtocolError::MissingPayload(self.header.request.kind))
    }
}

/// The frames of an error reply (`error`, the reason), as the publisher sends it.
pub fn encode_error(reason: &str) -> Vec<Vec<u8>> {
    vec![b"error".to_vec(), reason.as_bytes().to_vec()]
}

/// Whether a reply of this type carries a payload frame.
pub fn reply_has_payload(kind: RequestType) -> Option<bool> {
    match kind {
        RequestType::FullTree
        | RequestType::Status
        | RequestType::Blackboard
        | RequestType::HooksDump
        | RequestType::GetTransitions => Some(true),
        RequestType::HookInsert
        | RequestType::HookRemove
        | RequestType::BreakpointUnlock
        | RequestType::RemoveAllHooks
        | RequestType::DisableAllHooks
        | RequestType::BreakpointReached => Some(false),
        // `start` answers with the time, `stop` with nothing.
        RequestType::ToggleRecording => None,
    }
}

/// Reads the frames of a reply to `request`: an `error` reply becomes [`ProtocolError::Server`]; the header
/// must be 22 bytes, protocol 2, with the request's type and id; the payload frame must be there exactly
/// when the type has one.
pub fn decode_reply(frames: &[&[u8]], request: &RequestHeader) -> Result<Reply, ProtocolError> {
    let first = frames.first().ok_or(ProtocolError::NoFrames)?;
    if *first == b"error" {
        let reason = frames
            .get(1)
            .map(|m| String::from_utf8_lossy(m).into_owned())
            .unwrap_or_else(|| "(no reason given)".into());
        return Err(ProtocolError::Server(reason));
    }
    if first.len() != REPLY_HEADER_LEN {
        return Err(ProtocolError::HeaderLength {
            what: "reply",
            expected: REPLY_HEADER_LEN,
            got: first.len(),
        });
    }
    if first[0] != PROTOCOL_ID {
        return Err(ProtocolError::Protocol(first[0]));
    }
    let got_id = u32::from_le_bytes([first[2], first[3], first[4], first[5]]);
    if first[1] != request.kind.byte() || got_id != request.id {
        return Err(ProtocolError::Mismatch {
            sent: (request.kind.byte(), request.id),
            got: (first[1], got_id),
        });
    }
    let header = ReplyHeader::decode(first)?;
    let kind = request.kind;
    let payload = match (reply_has_payload(kind), frames.len()) {
        (_, n) if n > 2 => return Err(ProtocolError::ExtraFrames { kind, frames: n }),
        (Some(true), 1) => return Err(ProtocolError::MissingPayload(kind)),
        (Some(false), 2) => return Err(ProtocolError::ExtraFrames { kind, frames: 2 }),
        (_, 2) => Some(frames[1].to_vec()),
        _ => None,
    };
    Ok(Reply { header, payload })
}

/// One node's entry in a STATUS reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeState {
    /// The node's uid (`_uid` in the tree XML).
    pub uid: u16,
    /// Its status now.
    pub status: NodeStatus,
    /// For an idle node that has run: the status it had before it went back to idle (the publisher sends
    /// 10 + that status).
    pub idle_from: Option<NodeStatus>,
}

impl NodeState {
    /// The byte the publisher sends for this state.
    pub fn byte(&self) -> u8 {
        match (self.status, self.idle_from) {
            (NodeStatus::Idle, Some(prev)) if prev != NodeStatus::Idle => 10 + prev.byte(),
            (s, _) => s.byte(),
        }
    }
}

/// Reads a status byte of a STATUS reply: 0-4, or 11-14 for idle after running, success, failure, skipped.
pub fn decode_status_byte(uid: u16, value: u8) -> Result<NodeState, ProtocolError> {
    if let Some(status) = NodeStatus::from_byte(value) {
        return Ok(NodeState {
            uid,
            status,
            idle_from: None,
        });
    }
    match value.checked_sub(10).and_then(NodeStatus::from_byte) {
        Some(prev) if prev != NodeStatus::Idle => Ok(NodeState {
            uid,
            status: NodeStatus::Idle,
            idle_from: Some(prev),
        }),
        _ => Err(ProtocolError::UnknownStatus { uid, value }),
    }
}

/// Reads a STATUS payload: 3 bytes per node.
pub fn decode_status(payload: &[u8]) -> Result<Vec<NodeState>, ProtocolError> {
    if !payload.len().is_multiple_of(STATUS_RECORD_LEN) {
        return Err(ProtocolError::PayloadLength {
            kind: RequestType::Status,
            record: STATUS_RECORD_LEN,
            got: payload.len(),
        });
    }
    payload
        .chunks_exact(STATUS_RECORD_LEN)
        .map(|c| decode_status_byte(u16::from_le_bytes([c[0], c[1]]), c[2]))
        .collect()
}

/// Writes a STATUS payload.
pub fn encode_status(states: &[NodeState]) -> Vec<u8> {
    let mut out = Vec::with_capacity(states.len() * STATUS_RECORD_LEN);
    for s in states {
        out.extend_from_slice(&s.uid.to_le_bytes());
        out.push(s.byte());
    }
    out
}

/// One recorded status change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    /// Microseconds since the recording started (BT.CPP's publisher) or since the log's first timestamp.
    pub time_us: u64,
    /// The node's uid.
    pub uid: u16,
    /// The status it changed to.
    pub status: NodeStatus,
}

/// Reads 9-byte transition records (a GET_TRANSITIONS payload; a `.btlog` file's records are the same).
pub fn decode_transitions(payload: &[u8]) -> Result<Vec<Transition>, ProtocolError> {
    if !payload.len().is_multiple_of(TRANSITION_RECORD_LEN) {
        return Err(ProtocolError::PayloadLength {
            kind: RequestType::GetTransitions,
            record: TRANSITION_RECORD_LEN,
            got: payload.len(),
        });
    }
    payload
        .chunks_exact(TRANSITION_RECORD_LEN)
        .map(|c| {
            let mut t = [0u8; 8];
            t[..6].copy_from_slice(&c[..6]);
            let uid = u16::from_le_bytes([c[6], c[7]]);
            let status = NodeStatus::from_byte(c[8])
                .ok_or(ProtocolError::UnknownStatus { uid, value: c[8] })?;
            Ok(Transition {
                time_us: u64::from_le_bytes(t),
                uid,
                status,
            })
        })
        .collect()
}

/// Writes transition records; times above [`MAX_TRANSITION_TIME_US`] are clamped to it.
pub fn encode_transitions(transitions: &[Transition]) -> Vec<u8> {
    let mut out = Vec::with_capacity(transitions.len() * TRANSITION_RECORD_LEN);
    for t in transitions {
        out.extend_from_slice(&t.time_us.min(MAX_TRANSITION_TIME_US).to_le_bytes()[..6]);
        out.extend_from_slice(&t.uid.to_le_bytes());
        out.push(t.status.byte());
    }
    out
}

/// Reads the reply to TOGGLE_RECORDING `start`: the publisher's clock in microseconds since the epoch, as
/// decimal text.
pub fn decode_recording_start(payload: &[u8]) -> Result<u64, ProtocolError> {
    let bad = |why: String| ProtocolError::Payload {
        kind: RequestType::ToggleRecording,
        why,
    };
    let text = std::str::from_utf8(payload).map_err(|_| bad("not UTF-8".into()))?;
    if text.is_empty() || !text.bytes().all(|b| b.is_ascii_digit()) {
        return Err(bad(format!(
            "expected the start time in microseconds, got {:?}",
            truncate(text, 40)
        )));
    }
    text.parse::<u64>()
        .map_err(|e| bad(format!("start time {text:?}: {e}")))
}

/// Reads the FULLTREE payload as text.
pub fn decode_full_tree(payload: &[u8]) -> Result<String, ProtocolError> {
    String::from_utf8(payload.to_vec()).map_err(|e| ProtocolError::Payload {
        kind: RequestType::FullTree,
        why: format!("not UTF-8 ({e})"),
    })
}

/// A blackboard's entries: key -> value (as BT.CPP exports it to JSON).
pub type BlackboardTable = BTreeMap<String, serde_json::Value>;

/// Reads a BLACKBOARD payload: MessagePack of a JSON object from blackboard name to its entries (an object,
/// or nil for an empty blackboard).
pub fn decode_blackboards(
    payload: &[u8],
) -> Result<BTreeMap<String, BlackboardTable>, ProtocolError> {
    let bad = |why: String| ProtocolError::Payload {
        kind: RequestType::Blackboard,
        why,
    };
    let value = super::msgpack::decode(payload).map_err(bad)?;
    let mut out = BTreeMap::new();
    match value {
        serde_json::Value::Null => {}
        serde_json::Value::Object(map) => {
            for (name, bb) in map {
                let table = match bb {
                    serde_json::Value::Null => BlackboardTable::new(),
                    serde_json::Value::Object(entries) => entries.into_iter().collect(),
                    other => {
                        return Err(bad(format!(
                            "blackboard {name:?} is {}, expected a map",
                            kind_of(&other)
                        )))
                    }
                };
                out.insert(name, table);
            }
        }
        other => {
            return Err(bad(format!(
                "expected a map of blackboards, got {}",
                kind_of(&other)
            )))
        }
    }
    Ok(out)
}

/// Writes a BLACKBOARD payload (MessagePack), an empty blackboard as nil like BT.CPP.
pub fn encode_blackboards(boards: &BTreeMap<String, BlackboardTable>) -> Vec<u8> {
    let value = serde_json::Value::Object(
        boards
            .iter()
            .map(|(name, table)| {
                let v = if table.is_empty() {
                    serde_json::Value::Null
                } else {
                    serde_json::Value::Object(
                        table.iter().map(|(k, v)| (k.clone(), v.clone())).collect(),
                    )
                };
                (name.clone(), v)
            })
            .collect(),
    );
    super::msgpack::encode(&value)
}

/// Where a hook runs: before the node is ticked, or after.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HookPosition {
    /// 0: before the tick (Groot2's breakpoints).
    Pre,
    /// 1: after the tick.
    Post,
}

impl HookPosition {
    fn number(self) -> i64 {
        match self {
            HookPosition::Pre => 0,
            HookPosition::Post => 1,
        }
    }
}

/// A hook as HOOK_INSERT and HOOKS_DUMP carry it (`BT::Monitor::Hook`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Hook {
    /// The node.
    pub uid: u16,
    /// Before or after the tick.
    pub position: HookPosition,
    /// `true`: a breakpoint (the tree waits for BREAKPOINT_UNLOCK); `false`: the node is replaced by
    /// `desired_status` without waiting.
    pub breakpoint: bool,
    /// Whether the hook is active.
    pub enabled: bool,
    /// Removed after it fired once.
    pub once: bool,
    /// The result the node returns when the hook replaces it (SKIPPED: tick the node as usual).
    pub desired_status: NodeStatus,
}

impl Hook {
    /// A breakpoint before `uid`'s tick, kept until removed, the node then ticked as usual.
    pub fn breakpoint(uid: u16) -> Hook {
        Hook {
            uid,
            position: HookPosition::Pre,
            breakpoint: true,
            enabled: true,
            once: false,
            desired_status: NodeStatus::Skipped,
        }
    }

    /// The JSON the publisher reads.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "enabled": self.enabled,
            "uid": self.uid,
            "mode": if self.breakpoint { 0 } else { 1 },
            "once": self.once,
            "desired_status": self.desired_status.name(),
            "position": self.position.number(),
        })
    }

    /// Reads one hook from the publisher's JSON.
    pub fn from_json(v: &serde_json::Value) -> Result<Hook, String> {
        let field = |k: &str| v.get(k).ok_or_else(|| format!("hook without {k:?}"));
        let uid = field("uid")?
            .as_u64()
            .and_then(|u| u16::try_from(u).ok())
            .ok_or("hook uid is not a 16-bit number")?;
        let position = match field("position")?.as_i64() {
            Some(0) => HookPosition::Pre,
            Some(1) => HookPosition::Post,
            _ => return Err("hook position is not 0 or 1".into()),
        };
        let breakpoint = match field("mode")?.as_i64() {
            Some(0) => true,
            Some(1) => false,
            _ => return Err("hook mode is not 0 or 1".into()),
        };
        let enabled = field("enabled")?
            .as_bool()
            .ok_or("hook 'enabled' is not a bool")?;
        let once = field("once")?
            .as_bool()
            .ok_or("hook 'once' is not a bool")?;
        let desired_status = field("desired_status")?
            .as_str()
            .and_then(NodeStatus::parse)
            .ok_or("hook 'desired_status' is not a status name")?;
        Ok(Hook {
            uid,
            position,
            breakpoint,
            enabled,
            once,
            desired_status,
        })
    }
}

/// Reads a HOOKS_DUMP payload (a JSON array of hooks).
pub fn decode_hooks(payload: &[u8]) -> Result<Vec<Hook>, ProtocolError> {
    let bad = |why: String| ProtocolError::Payload {
        kind: RequestType::HooksDump,
        why,
    };
    let v: serde_json::Value =
        serde_json::from_slice(payload).map_err(|e| bad(format!("not JSON: {e}")))?;
    let arr = v.as_array().ok_or_else(|| bad("not a JSON array".into()))?;
    arr.iter()
        .map(|h| Hook::from_json(h).map_err(bad))
        .collect()
}

/// The payload of HOOK_REMOVE for a hook at `uid`.
pub fn hook_remove_payload(uid: u16, position: HookPosition) -> Vec<u8> {
    serde_json::json!({"uid": uid, "position": position.number()})
        .to_string()
        .into_bytes()
}

/// The payload of BREAKPOINT_UNLOCK: release the breakpoint at `uid`; `result` SUCCESS or FAILURE makes
/// the node return that without being ticked, anything else ticks it as usual; `remove` drops the hook.
pub fn breakpoint_unlock_payload(
    uid: u16,
    position: HookPosition,
    result: NodeStatus,
    remove: bool,
) -> Vec<u8> {
    serde_json::json!({
        "uid": uid,
        "desired_status": result.name(),
        "position": position.number(),
        "remove_when_done": remove,
    })
    .to_string()
    .into_bytes()
}

/// Reads a BREAKPOINT_REACHED notification from the PUB socket: the request header (type `N`, any id) and
/// the node's uid as decimal text.
pub fn decode_breakpoint_reached(frames: &[&[u8]]) -> Result<u16, ProtocolError> {
    let first = frames.first().ok_or(ProtocolError::NoFrames)?;
    let header = RequestHeader::decode(first)?;
    if header.kind != RequestType::BreakpointReached {
        return Err(ProtocolError::Payload {
            kind: header.kind,
            why: "expected a breakpoint_reached notification".into(),
        });
    }
    let payload = frames.get(1).ok_or(ProtocolError::MissingPayload(
        RequestType::BreakpointReached,
    ))?;
    if frames.len() > 2 {
        return Err(ProtocolError::ExtraFrames {
            kind: RequestType::BreakpointReached,
            frames: frames.len(),
        });
    }
    std::str::from_utf8(payload)
        .ok()
        .filter(|t| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit()))
        .and_then(|t| t.parse::<u16>().ok())
        .ok_or_else(|| ProtocolError::Payload {
            kind: RequestType::BreakpointReached,
            why: "the node uid is not a 16-bit decimal number".into(),
        })
}

fn kind_of(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "nil",
        serde_json::Value::Bool(_) => "a bool",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "a map",
    }
}

fn truncate(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}
