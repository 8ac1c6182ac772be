//! BehaviorTree.CPP's SqliteLogger files (`.db3`, `.btdb`), native only (SQLite itself, bundled C).
//!
//! The schema (`src/loggers/bt_sqlite_logger.cpp`): `Definitions(session_id, date, xml_tree)` holds one row
//! per session (a logger opened with `append = true` adds a session to the file), `Nodes(session_id,
//! fullpath, node_uid)` each node's path, and `Transitions(timestamp, session_id, node_uid, duration, state,
//! extra_data)` every status change with its time in microseconds since the epoch (made strictly
//! increasing by the logger, so it can be the primary key). A session's times here count from its first
//! transition.

use super::{nodes_from_xml, BtLog, LogError, LogSource, Status, Transition};
use rusqlite::{Connection, OpenFlags, MAIN_DB};
use std::collections::HashMap;

fn db_error(session: Option<i64>, what: impl std::fmt::Display) -> LogError {
    let message = match session {
        Some(s) => format!("SQLite log, session {s}: {what}"),
        None => format!("SQLite log: {what}"),
    };
    LogError {
        offset: None,
        session,
        message,
    }
}

/// Reads every session of a SqliteLogger database (the file's bytes), in `session_id` order.
pub fn read_db3(bytes: &[u8]) -> Result<Vec<BtLog>, LogError> {
    if bytes.is_empty() {
        return Err(db_error(None, "the file is empty"));
    }
    let mut db = Connection::open_in_memory_with_flags(
        OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|e| db_error(None, format_args!("cannot open SQLite: {e}")))?;
    db.deserialize_read_exact(MAIN_DB, bytes, bytes.len(), true)
        .map_err(|e| db_error(None, format_args!("not a readable SQLite database: {e}")))?;
    let q = |e: rusqlite::Error| {
        db_error(
            None,
            format_args!("not a BT.CPP SqliteLogger database: {e}"),
        )
    };
    let mut defs = db
        .prepare("SELECT session_id, date, xml_tree FROM Definitions ORDER BY session_id")
        .map_err(q)?;
    let sessions: Vec<(i64, String, String)> = defs
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
        .map_err(q)?
        .collect::<Result<_, _>>()
        .map_err(|e| db_error(None, format_args!("reading the Definitions table: {e}")))?;
    let mut out = Vec::with_capacity(sessions.len());
    for (session, date, xml) in sessions {
        let e = |what: &dyn std::fmt::Display| db_error(Some(session), what);
        let mut nodes = nodes_from_xml(&xml).map_err(|x| {
            e(&format_args!(
                "in the tree XML, at byte {}: {}",
                x.offset, x.message
            ))
        })?;
        let mut paths = db
            .prepare("SELECT node_uid, fullpath FROM Nodes WHERE session_id = ?1")
            .map_err(|x| e(&x))?;
        let rows: Vec<(i64, Option<String>)> = paths
            .query_map([session], |r| Ok((r.get(0)?, r.get(1)?)))
            .map_err(|x| e(&x))?
            .collect::<Result<_, _>>()
            .map_err(|x| e(&format_args!("reading the Nodes table: {x}")))?;
        let fullpath: HashMap<i64, String> = rows
            .into_iter()
            .filter_map(|(u, p)| p.map(|p| (u, p)))
            .collect();
        for n in &mut nodes {
            if let Some(p) = fullpath.get(&i64::from(n.uid)) {
                n.path = p.clone();
            }
        }
        let by_uid: HashMap<u16, usize> =
            nodes.iter().enumerate().map(|(i, n)| (n.uid, i)).collect();
        let mut stmt = db
            .prepare(
                "SELECT timestamp, node_uid, state FROM Transitions WHERE session_id = ?1 \
                 ORDER BY timestamp",
            )
            .map_err(|x| e(&x))?;
        let rows: Vec<(i64, i64, i64)> = stmt
            .query_map([session], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
            .map_err(|x| e(&x))?
            .collect::<Result<_, _>>()
            .map_err(|x| e(&format_args!("reading the Transitions table: {x}")))?;
        let start = rows.first().map_or(0, |r| r.0);
        let mut last: HashMap<u16, Status> = HashMap::new();
        let mut transitions = Vec::with_capacity(rows.len());
        for (k, (ts, uid, state)) in rows.into_iter().enumerate() {
            let to = u8::try_from(state)
                .ok()
                .and_then(Status::from_byte)
                .ok_or_else(|| {
                    e(&format_args!(
                        "transition {k} (timestamp {ts}): unknown state {state} (BT.CPP's are 0 IDLE to 4 SKIPPED)"
                    ))
                })?;
            let node = u16::try_from(uid)
                .ok()
                .and_then(|u| by_uid.get(&u).map(|&i| (u, i)));
            let Some((uid, i)) = node else {
                return Err(e(&format_args!(
                    "transition {k} (timestamp {ts}): node uid {uid} is not in the tree"
                )));
            };
            let from = last.insert(uid, to).unwrap_or(Status::Idle);
            transitions.push(Transition {
                t: ts.wrapping_sub(start) as f64 / 1e6,
                uid,
                path: nodes[i].path.clone(),
                from,
                to,
            });
        }
        out.push(BtLog {
            source: LogSource::Sqlite { session, date },
            xml,
            nodes,
            start_us: start,
            transitions,
            truncated: None,
        });
    }
    Ok(out)
}
