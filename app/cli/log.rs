//! `bt-builder log`: reads a BehaviorTree.CPP log (`.btlog` of FileLogger2, `.db3` of SqliteLogger) and prints
//! its transitions or per-node statistics.

use super::{EXIT_OK, EXIT_UNREADABLE};
use crate::btlog::{self, BtLog, LogSource, Status};
use std::io::Write;
use std::path::PathBuf;

/// The options of `bt-builder log`.
#[derive(Debug, Clone)]
pub struct LogArgs {
    /// The log file.
    pub file: PathBuf,
    /// One JSON object per line instead of a table.
    pub json: bool,
    /// Only nodes whose path contains this.
    pub node: Option<String>,
    /// Only transitions at or after this many seconds.
    pub from: Option<f64>,
    /// Only transitions at or before this many seconds.
    pub to: Option<f64>,
    /// Per-node statistics instead of transitions.
    pub stats: bool,
    /// With a SQLite log: only this session.
    pub session: Option<i64>,
}

fn describe(log: &BtLog) -> String {
    match &log.source {
        LogSource::FileLogger2 => "BT.CPP FileLogger2 (4.3 and later)".into(),
        LogSource::FileLogger2Packed => "BT.CPP FileLogger2 (4.2, packed records)".into(),
        LogSource::Live { address } => format!("watched live at {address}"),
        LogSource::Sqlite { session, date } => {
            format!("BT.CPP SqliteLogger, session {session} ({date})")
        }
    }
}

/// Runs `bt-builder log`: exit 0 when printed, 2 when the file cannot be read or is malformed.
pub fn run(a: &LogArgs) -> i32 {
    let bytes = match std::fs::read(&a.file) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{}: cannot read: {e}", a.file.display());
            return EXIT_UNREADABLE;
        }
    };
    let mut logs = match btlog::read(&bytes) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("{}: {e}", a.file.display());
            return EXIT_UNREADABLE;
        }
    };
    if let Some(s) = a.session {
        logs.retain(|l| matches!(l.source, LogSource::Sqlite { session, .. } if session == s));
        if logs.is_empty() {
            eprintln!("{}: no session {s} in this log", a.file.display());
            return EXIT_UNREADABLE;
        }
    }
    for l in &logs {
        if let Some(t) = &l.truncated {
            eprintln!("warning: {}: {t}", a.file.display());
        }
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let sqlite = bytes.starts_with(btlog::SQLITE_MAGIC);
    let node = a.node.as_deref();
    for log in &logs {
        let session = match log.source {
            LogSource::Sqlite { session, .. } => Some(session),
            _ => None,
        };
        if !a.json {
            let shown = log.filter(node, a.from, a.to).count();
            let _ = writeln!(
                out,
                "{}: {}, {} nodes, {} transitions ({shown} shown), {:.3} s",
                a.file.display(),
                describe(log),
                log.nodes.len(),
                log.transitions.len(),
                log.end()
            );
        }
        if a.stats {
            let stats = log.stats(node, a.from, a.to);
            if a.json {
                for s in &stats {
                    let mut line = format!(
                        "{{\"uid\": {}, \"path\": {}, \"running\": {}",
                        s.uid,
                        serde_json::Value::from(s.path.as_str()),
                        btlog::json_number(s.running)
                    );
                    for st in Status::ALL {
                        line.push_str(&format!(", \"{st}\": {}", s.count(st)));
                    }
                    if let Some(id) = session.filter(|_| sqlite) {
                        line.push_str(&format!(", \"session\": {id}"));
                    }
                    line.push('}');
                    let _ = writeln!(out, "{line}");
                }
            } else {
                let w = stats.iter().map(|s| s.path.len()).max().unwrap_or(4).max(4);
                let _ = writeln!(
                    out,
                    "{:>5}  {:<w$}  {:>11}  {:>5}  {:>7}  {:>7}  {:>7}  {:>7}",
                    "uid",
                    "path",
                    "running (s)",
                    "IDLE",
                    "RUNNING",
                    "SUCCESS",
                    "FAILURE",
                    "SKIPPED"
                );
                for s in &stats {
                    let _ = writeln!(
                        out,
                        "{:>5}  {:<w$}  {:>11.3}  {:>5}  {:>7}  {:>7}  {:>7}  {:>7}",
                        s.uid,
                        s.path,
                        s.running,
                        s.count(Status::Idle),
                        s.count(Status::Running),
                        s.count(Status::Success),
                        s.count(Status::Failure),
                        s.count(Status::Skipped)
                    );
                }
            }
            continue;
        }
        if a.json {
            for t in log.filter(node, a.from, a.to) {
                let mut line = t.to_json_line();
                if let Some(id) = session.filter(|_| sqlite) {
                    line.pop();
                    line.push_str(&format!(", \"session\": {id}}}"));
                }
                let _ = writeln!(out, "{line}");
            }
        } else {
            let _ = writeln!(
                out,
                "{:>12}  {:>5}  {:<7}    {:<7}  path",
                "t (s)", "uid", "from", "to"
            );
            for t in log.filter(node, a.from, a.to) {
                let _ = writeln!(
                    out,
                    "{:>12.6}  {:>5}  {:<7} -> {:<7}  {}",
                    t.t,
                    t.uid,
                    t.from.name(),
                    t.to.name(),
                    t.path
                );
            }
        }
    }
    let _ = out.flush();
    EXIT_OK
}
