//! `bt-builder monitor HOST:PORT`: watches a BehaviorTree.CPP tree through its Groot2 publisher and prints
//! every transition.

use super::{EXIT_OK, EXIT_UNREADABLE};
use crate::groot2::{ConnectionState, Monitor, MonitorOptions, ObservedTransition};
use std::io::Write;
use std::time::{Duration, Instant};

/// The options of `bt-builder monitor`.
pub struct MonitorArgs {
    /// `HOST:PORT` of the publisher.
    pub address: String,
    /// Stop after this many seconds; `None` runs until killed.
    pub duration: Option<f64>,
    /// One JSON object per line instead of text.
    pub json: bool,
    /// Poll STATUS instead of recording transitions.
    pub no_recording: bool,
    /// Milliseconds between polls.
    pub poll_ms: u64,
}

/// Seconds since the first session's start, for a transition.
fn seconds(t: &ObservedTransition, first_start_us: u64) -> f64 {
    let offset = t.session_start_us.saturating_sub(first_start_us);
    (offset + t.time_us) as f64 / 1e6
}

/// Runs the monitor; exit 0 when it connected (and ran for the duration), 2 when the address is not
/// `HOST:PORT` or no connection was made within the duration.
pub fn run(a: &MonitorArgs) -> i32 {
    if let Some(d) = a.duration {
        if !(d.is_finite() && d >= 0.0) {
            eprintln!("--duration must be a non-negative number of seconds");
            return EXIT_UNREADABLE;
        }
    }
    let options = MonitorOptions {
        poll_interval: Duration::from_millis(a.poll_ms.max(1)),
        use_recording: !a.no_recording,
        blackboard_interval: None,
        ..Default::default()
    };
    let mut monitor = match Monitor::start(&a.address, options) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("bt-builder monitor: {e}");
            return EXIT_UNREADABLE;
        }
    };
    let end = a
        .duration
        .map(|d| Instant::now() + Duration::from_secs_f64(d));
    let mut connected_once = false;
    let mut last_state: Option<ConnectionState> = None;
    let mut first_start: Option<u64> = None;
    let mut said: Option<String> = None;
    loop {
        // Errors first (a lost connection, dropped transitions), then the state they led to.
        for e in monitor.take_errors() {
            if !e.starts_with("cannot connect") {
                eprintln!("monitor: {e}");
                said = Some(e);
            }
        }
        let state = monitor.state();
        if last_state.as_ref() != Some(&state) {
            match &state {
                ConnectionState::Connected { recording } => {
                    connected_once = true;
                    let nodes = monitor.tree().map(|t| t.served.nodes.len()).unwrap_or(0);
                    eprintln!(
                        "monitor: connected to {}, {} ({nodes} nodes)",
                        a.address,
                        if *recording {
                            "recording transitions"
                        } else {
                            "polling statuses"
                        }
                    );
                }
                ConnectionState::Connecting {
                    last_error: Some(e),
                } => {
                    if said.as_ref() == Some(e) {
                        eprintln!("monitor: connecting again");
                    } else {
                        eprintln!("monitor: {e}; connecting again");
                    }
                }
                ConnectionState::Connecting { last_error: None } => {}
            }
            last_state = Some(state);
        }
        if !print(&monitor.take_transitions(), &mut first_start, a.json) {
            return EXIT_OK;
        }
        if let Some(end) = end {
            if Instant::now() >= end {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // Whatever arrived in the last poll.
    monitor.stop();
    print(&monitor.take_transitions(), &mut first_start, a.json);
    if connected_once {
        EXIT_OK
    } else {
        eprintln!(
            "bt-builder monitor: could not connect to {} (is a Groot2 publisher running there?)",
            a.address
        );
        EXIT_UNREADABLE
    }
}

/// Prints transitions; `false` when standard output is closed.
fn print(ts: &[ObservedTransition], first_start: &mut Option<u64>, json: bool) -> bool {
    if ts.is_empty() {
        return true;
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for t in ts {
        let first = *first_start.get_or_insert(t.session_start_us);
        let secs = seconds(t, first);
        let line = if json {
            // The exact shape `{"t": 1.25, "uid": 3, "path": "...", "from": "IDLE", "to": "RUNNING"}`.
            format!(
                "{{\"t\": {}, \"uid\": {}, \"path\": {}, \"from\": \"{}\", \"to\": \"{}\"}}",
                serde_json::Value::from(secs),
                t.uid,
                serde_json::Value::from(t.path.as_str()),
                t.from.name(),
                t.to.name()
            )
        } else {
            format!(
                "{secs:10.6} s  {:>5}  {:<40}  {} -> {}",
                t.uid,
                t.path,
                t.from.name(),
                t.to.name()
            )
        };
        if writeln!(out, "{line}").is_err() {
            return false;
        }
    }
    out.flush().is_ok()
}
