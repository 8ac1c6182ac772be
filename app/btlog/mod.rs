//! BehaviorTree.CPP 4 log files: reading `.btlog` (FileLogger2) and `.db3` (SqliteLogger) files, per-node
//! statistics, and writing this project's own simulated runs as `.btlog` files that Groot2 opens.
//!
//! No UI here: the CLI (`bt-builder log`, `bt-builder run --btlog`) and the app use the same functions.
//!
//! - [`read_btlog`] reads a FileLogger2 file: the current layout (BT.CPP 4.3 and later: the magic
//!   `BTCPP4-FileLogger2`, a version byte 1, a u32 XML length, the tree XML, a u64 first timestamp in
//!   microseconds, then 9-byte records: 6-byte little-endian microsecond offset, u16 uid, u8 status) and the
//!   older one of BT.CPP 4.2 (no magic and no version byte; 8-byte records packing a 45-bit offset, a 16-bit
//!   uid and a 3-bit status into one little-endian u64, lowest bits first).
//! - [`read_db3`] (native only) reads every session of a SqliteLogger database.
//! - [`read`] tells the two apart by content.
//! - The tree in a log is BT.CPP's own XML with `_uid` on every node and `_fullpath` on every subtree; it
//!   becomes a table of [`LogNode`]s (uid, BT.CPP's path, type, name, parent) by [`nodes_from_xml`].
//! - [`NodeStats`] ([`BtLog::stats`]) counts statuses and time spent RUNNING per node; [`BtLog::filter`]
//!   picks transitions by node path and time.
//! - [`LogLayout`] and [`write_btlog`] write a run of this project's executor as a current-format `.btlog`;
//!   [`sim_btlog`] does it for the events of a simulated run.
//!
//! Malformed input is a [`LogError`] naming the byte offset (or the SQLite session), never a panic; a file
//! whose last record is cut (a logger still writing, a copy cut short) reads with the whole records before
//! it kept and the cut reported in [`BtLog::truncated`].

mod stats;
mod write;
mod xml;

#[cfg(not(target_arch = "wasm32"))]
mod sqlite;

pub use stats::NodeStats;
pub use write::{sim_btlog, status_of_state, write_btlog, LogLayout};
pub use xml::{nodes_from_xml, XmlError};

#[cfg(not(target_arch = "wasm32"))]
pub use sqlite::read_db3;

use std::collections::HashMap;
use std::fmt;

/// The 18 bytes a current FileLogger2 file starts with.
pub const MAGIC: &[u8; 18] = b"BTCPP4-FileLogger2";
/// The version byte after [`MAGIC`] this reader knows.
pub const VERSION: u8 = 1;
/// The first bytes of every SQLite 3 database file.
pub const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";

/// A node status as BehaviorTree.CPP numbers it (`BT::NodeStatus`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Status {
    /// 0: not ticked since it was last reset.
    Idle,
    /// 1: ticked and not yet done.
    Running,
    /// 2: done with success.
    Success,
    /// 3: done with failure.
    Failure,
    /// 4: skipped (a precondition such as `_skipIf` said so).
    Skipped,
}

impl Status {
    /// Every status, in BT.CPP's numbering.
    pub const ALL: [Status; 5] = [
        Status::Idle,
        Status::Running,
        Status::Success,
        Status::Failure,
        Status::Skipped,
    ];

    /// The status of BT.CPP's number, or `None` for a number BT.CPP does not use.
    pub fn from_byte(b: u8) -> Option<Status> {
        Status::ALL.get(usize::from(b)).copied()
    }

    /// BT.CPP's number.
    pub fn byte(self) -> u8 {
        self as u8
    }

    /// BT.CPP's name: `IDLE`, `RUNNING`, `SUCCESS`, `FAILURE`, `SKIPPED`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Idle => "IDLE",
            Status::Running => "RUNNING",
            Status::Success => "SUCCESS",
            Status::Failure => "FAILURE",
            Status::Skipped => "SKIPPED",
        }
    }

    /// The status named by BT.CPP's name (as [`Status::name`] writes it).
    pub fn parse(name: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|s| s.name() == name)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One node of the tree a log holds, from its XML.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogNode {
    /// BT.CPP's uid (`_uid`), what the records name.
    pub uid: u16,
    /// BT.CPP's path of the node (`TreeNode::fullPath()`): the enclosing subtree's path and `/`, then the
    /// node's name; when the name is the node's type (no `name` was given), `::uid` follows. A `SubTree`
    /// node's path is its `_fullpath`. Examples: `try0`, `fetch_cup/grasp/g_open`, `Inverter::19`.
    pub path: String,
    /// The node's type: the XML element's name (`Sequence`, `SubTree`, an action's ID).
    pub kind: String,
    /// The node's `name` attribute (the type when there is none; a `SubTree`'s subtree ID).
    pub name: String,
    /// The parent node's uid (`None` for the main tree's first node). A subtree's first node has the
    /// `SubTree` node as parent.
    pub parent: Option<u16>,
    /// The path of the subtree instance the node belongs to (`""` for the main tree).
    pub subtree: String,
}

/// One status change of one node.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// Seconds since the log's first timestamp.
    pub t: f64,
    /// The node's uid.
    pub uid: u16,
    /// The node's path ([`LogNode::path`]).
    pub path: String,
    /// The status before: the node's previous record's, or IDLE for its first.
    pub from: Status,
    /// The status after.
    pub to: Status,
}

impl Transition {
    /// The transition as one JSON line, exactly `{"t": 1.25, "uid": 3, "path": "...", "from": "IDLE", "to": "RUNNING"}`
    /// (fields in that order, a space after each colon and comma).
    pub fn to_json_line(&self) -> String {
        format!(
            "{{\"t\": {}, \"uid\": {}, \"path\": {}, \"from\": \"{}\", \"to\": \"{}\"}}",
            json_number(self.t),
            self.uid,
            serde_json::Value::from(self.path.as_str()),
            self.from,
            self.to
        )
    }
}

/// `t` as JSON writes numbers (`1.25`, `0.0`); a non-finite value (which no reader here makes) as 0.
pub(crate) fn json_number(t: f64) -> String {
    serde_json::Number::from_f64(t)
        .map(|n| n.to_string())
        .unwrap_or_else(|| "0".into())
}

/// Which kind of file a log came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LogSource {
    /// A FileLogger2 file of BT.CPP 4.3 or later (magic, version byte, 9-byte records).
    FileLogger2,
    /// A FileLogger2 file of BT.CPP 4.2 (no magic, 8-byte packed records).
    FileLogger2Packed,
    /// Transitions watched live over the Groot2 protocol (the app's monitor), not read from a file.
    Live {
        /// The publisher's address.
        address: String,
    },
    /// One session of a SqliteLogger database.
    Sqlite {
        /// The session's `session_id`.
        session: i64,
        /// The session's `date` as SQLite wrote it (local time, `YYYY-MM-DD HH:MM:SS`).
        date: String,
    },
}

/// A cut last record: the whole records before it were kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Truncated {
    /// The byte offset where the cut record starts.
    pub offset: usize,
    /// How many of its bytes are there.
    pub bytes: usize,
    /// How long a record is.
    pub record_len: usize,
}

impl fmt::Display for Truncated {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the last record at byte {} is cut ({} of {} bytes); the whole records before it are kept",
            self.offset, self.bytes, self.record_len
        )
    }
}

/// A log read: the tree and every transition in the order they were logged.
#[derive(Debug, Clone, PartialEq)]
pub struct BtLog {
    /// Which kind of file (and which session) this is.
    pub source: LogSource,
    /// The tree as BT.CPP wrote it (with `_uid` and `_fullpath` attributes).
    pub xml: String,
    /// The tree's nodes in the XML's order (main tree first, then each subtree instance).
    pub nodes: Vec<LogNode>,
    /// The first timestamp: microseconds since the Unix epoch (a .btlog's header; a SQLite session's
    /// first transition).
    pub start_us: i64,
    /// The transitions in file order.
    pub transitions: Vec<Transition>,
    /// Set when the last record was cut.
    pub truncated: Option<Truncated>,
}

/// Why a log cannot be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogError {
    /// The byte offset in the file where the problem is, when it is about a place in a .btlog file.
    pub offset: Option<usize>,
    /// The SQLite session, when it is about one.
    pub session: Option<i64>,
    /// What is wrong (it names the offset or session too).
    pub message: String,
}

impl LogError {
    pub(crate) fn at(offset: usize, message: impl fmt::Display) -> LogError {
        LogError {
            offset: Some(offset),
            session: None,
            message: format!("at byte {offset}: {message}"),
        }
    }
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for LogError {}

/// Reads a log file of either kind, told apart by content: a SQLite database gives one [`BtLog`] per
/// session (native only; on the web it is an error), anything else is read as a .btlog file.
pub fn read(bytes: &[u8]) -> Result<Vec<BtLog>, LogError> {
    if bytes.starts_with(SQLITE_MAGIC) {
        #[cfg(not(target_arch = "wasm32"))]
        return read_db3(bytes);
        #[cfg(target_arch = "wasm32")]
        return Err(LogError {
            offset: None,
            session: None,
            message: "SQLite logs (.db3) are not read in the browser build".into(),
        });
    }
    read_btlog(bytes).map(|l| vec![l])
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at.checked_add(4)?)
        .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    let s = b.get(at..at.checked_add(8)?)?;
    let mut a = [0u8; 8];
    a.copy_from_slice(s);
    Some(u64::from_le_bytes(a))
}

/// Reads a FileLogger2 `.btlog` file (either layout; see the module documentation).
pub fn read_btlog(bytes: &[u8]) -> Result<BtLog, LogError> {
    let (source, len_at) = if bytes.starts_with(MAGIC) {
        match bytes.get(MAGIC.len()) {
            None => {
                return Err(LogError::at(
                    MAGIC.len(),
                    "the file ends after the magic, before the version byte",
                ))
            }
            Some(&VERSION) => (LogSource::FileLogger2, MAGIC.len() + 1),
            Some(&v) => {
                return Err(LogError::at(
                    MAGIC.len(),
                    format_args!(
                        "unknown FileLogger2 version {v} (this reader knows version {VERSION})"
                    ),
                ))
            }
        }
    } else if MAGIC.starts_with(bytes) && !bytes.is_empty() {
        return Err(LogError::at(
            bytes.len(),
            "the file ends inside the magic 'BTCPP4-FileLogger2'",
        ));
    } else if bytes.len() >= 5 && bytes[4] == b'<' {
        // BT.CPP 4.2: the XML length comes first, and the XML starts with '<'.
        (LogSource::FileLogger2Packed, 0)
    } else if bytes.is_empty() {
        return Err(LogError::at(0, "the file is empty"));
    } else {
        return Err(LogError::at(
            0,
            "not a BehaviorTree.CPP log: it starts neither with 'BTCPP4-FileLogger2' (BT.CPP 4.3 and later) \
             nor with an XML length and '<' (BT.CPP 4.2), nor is it a SQLite database",
        ));
    };
    let xml_len = u32_at(bytes, len_at).ok_or_else(|| {
        LogError::at(
            len_at,
            format_args!(
                "the header is cut: the 4-byte XML length needs bytes {len_at}..{}, the file has {}",
                len_at + 4,
                bytes.len()
            ),
        )
    })? as usize;
    let xml_at = len_at + 4;
    let xml_end = xml_at.checked_add(xml_len).filter(|&e| e <= bytes.len());
    let Some(xml_end) = xml_end else {
        return Err(LogError::at(
            len_at,
            format_args!(
                "the XML length {xml_len} runs past the end of the file (the XML would end at byte {}, the file has {} bytes)",
                xml_at as u64 + xml_len as u64,
                bytes.len()
            ),
        ));
    };
    let xml = std::str::from_utf8(&bytes[xml_at..xml_end])
        .map_err(|e| LogError::at(xml_at + e.valid_up_to(), "the tree XML is not valid UTF-8"))?;
    let nodes = nodes_from_xml(xml).map_err(|e| LogError {
        offset: Some(xml_at + e.offset),
        session: None,
        message: format!(
            "in the tree XML (bytes {xml_at}..{xml_end}), at byte {}: {}",
            xml_at + e.offset,
            e.message
        ),
    })?;
    let start_at = xml_end;
    let start = u64_at(bytes, start_at).ok_or_else(|| {
        LogError::at(
            start_at,
            format_args!(
                "the header is cut: the 8-byte first timestamp needs bytes {start_at}..{}, the file has {}",
                start_at + 8,
                bytes.len()
            ),
        )
    })?;
    let records_at = start_at + 8;
    let record_len = match source {
        LogSource::FileLogger2Packed => 8,
        _ => 9,
    };
    let by_uid: HashMap<u16, usize> = nodes.iter().enumerate().map(|(i, n)| (n.uid, i)).collect();
    let body = &bytes[records_at..];
    let whole = body.len() / record_len;
    let mut last: HashMap<u16, Status> = HashMap::new();
    let mut transitions = Vec::with_capacity(whole);
    for k in 0..whole {
        let at = records_at + k * record_len;
        let r = &body[k * record_len..(k + 1) * record_len];
        let (offset_us, uid, status) = if record_len == 9 {
            let mut t = [0u8; 8];
            t[..6].copy_from_slice(&r[..6]);
            (
                u64::from_le_bytes(t),
                u16::from_le_bytes([r[6], r[7]]),
                r[8],
            )
        } else {
            let mut a = [0u8; 8];
            a.copy_from_slice(r);
            let v = u64::from_le_bytes(a);
            (
                v & ((1 << 45) - 1),
                ((v >> 45) & 0xffff) as u16,
                (v >> 61) as u8,
            )
        };
        let to = Status::from_byte(status).ok_or_else(|| {
            LogError::at(
                at,
                format_args!(
                    "record {k}: unknown status {status} (BT.CPP's are 0 IDLE to 4 SKIPPED)"
                ),
            )
        })?;
        let Some(&i) = by_uid.get(&uid) else {
            return Err(LogError::at(
                at,
                format_args!("record {k}: node uid {uid} is not in the tree"),
            ));
        };
        let from = last.insert(uid, to).unwrap_or(Status::Idle);
        transitions.push(Transition {
            t: offset_us as f64 / 1e6,
            uid,
            path: nodes[i].path.clone(),
            from,
            to,
        });
    }
    let rest = body.len() % record_len;
    let truncated = (rest > 0).then(|| Truncated {
        offset: records_at + whole * record_len,
        bytes: rest,
        record_len,
    });
    Ok(BtLog {
        source,
        xml: xml.to_string(),
        nodes,
        start_us: start as i64,
        transitions,
        truncated,
    })
}

impl BtLog {
    /// The node with this uid.
    pub fn node(&self, uid: u16) -> Option<&LogNode> {
        self.nodes.iter().find(|n| n.uid == uid)
    }

    /// The transitions whose path contains `node` (when given) and whose time lies in `from..=to` (each
    /// bound when given), in file order.
    pub fn filter<'a>(
        &'a self,
        node: Option<&'a str>,
        from: Option<f64>,
        to: Option<f64>,
    ) -> impl Iterator<Item = &'a Transition> + 'a {
        self.transitions.iter().filter(move |t| {
            node.is_none_or(|n| t.path.contains(n))
                && from.is_none_or(|f| t.t >= f)
                && to.is_none_or(|e| t.t <= e)
        })
    }

    /// The time of the last transition (0 without any).
    pub fn end(&self) -> f64 {
        self.transitions.last().map_or(0.0, |t| t.t)
    }

    /// Per-node statistics over `from..=to` (each bound when given; see [`NodeStats`]) for the nodes whose
    /// path contains `node` (every node when `None`), in the order of [`BtLog::nodes`].
    pub fn stats(&self, node: Option<&str>, from: Option<f64>, to: Option<f64>) -> Vec<NodeStats> {
        stats::compute(self, node, from, to)
    }
}
