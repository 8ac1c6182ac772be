//! One entry function per kind of input the program reads, shared by the fuzz targets in `fuzz/` and by the
//! corpus replay test (`tests/fuzz_corpus.rs`), so both run exactly the same code.
//!
//! Every function takes raw bytes (read as UTF-8 with invalid sequences replaced, so every input means
//! something) and must return without panicking, whatever they are. Where a parse succeeds the function goes
//! on to what the program does next with the result, and checks the round trips that should hold: a tree read
//! from any format is written back in each format and read again, and must come back the same.
//!
//! Not part of the public API.

use crate::format::{btcpp, json, mdsl};
use crate::tree::{Arg, Tree};
use std::borrow::Cow;

/// The input as text.
fn text(data: &[u8]) -> Cow<'_, str> {
    String::from_utf8_lossy(data)
}

/// Every argument of every call in the tree is finite (JSON has no infinities or NaN: they export as `null`).
fn all_numbers_finite(tree: &Tree) -> bool {
    tree.ids().all(|id| {
        let n = tree.node(id);
        let a = &n.attrs;
        n.kind
            .call()
            .into_iter()
            .chain(a.while_.as_ref().map(|g| &g.call))
            .chain(a.until.as_ref().map(|g| &g.call))
            .chain(a.entry.iter())
            .chain(a.exit.iter())
            .chain(a.step.iter())
            .flat_map(|c| c.args.iter())
            .all(|x| !matches!(x, Arg::Number(v) if !v.is_finite()))
    })
}

/// Writes a tree read from some format in every format that can express it, reads each back and checks
/// that the tree is unchanged. `from_mdsl`: the tree's names came from MDSL words, so MDSL can print them.
fn round_trips(tree: &Tree, from_mdsl: bool) {
    // MDSL: print, parse, same tree; the printed text is a fixed point.
    if from_mdsl && mdsl::unprintable(tree).is_none() {
        let text = mdsl::print(tree);
        let back = mdsl::parse(&text)
            .unwrap_or_else(|e| panic!("printed MDSL does not parse: {e}\n{text}"));
        assert!(
            back.same_structure(tree),
            "MDSL round trip changed the tree:\n{text}"
        );
        assert_eq!(
            mdsl::print(&back),
            text,
            "printed MDSL is not a fixed point"
        );
    } else {
        let _ = mdsl::print(tree);
    }
    // Mistreevous JSON: export, import, same tree; the export is stable.
    let exported = json::export_string(tree);
    match json::import(&exported) {
        Ok(back) => {
            if all_numbers_finite(tree) {
                assert!(
                    back.same_structure(tree),
                    "JSON round trip changed the tree:\n{exported}"
                );
                assert_eq!(
                    json::export_string(&back),
                    exported,
                    "JSON export is unstable"
                );
            }
        }
        // serde_json stops at 128 levels of nesting: a deep tree (each composite is an object and an array)
        // exports to JSON that cannot be read back. Anything else is a bug.
        Err(e) => assert!(
            e.message.contains("recursion limit"),
            "exported JSON does not import: {e}\n{exported}"
        ),
    }
    // BehaviorTree.CPP: export what has an equivalent, import, same tree; the export is stable.
    if let Ok(xml) = btcpp::export(tree) {
        let back = btcpp::import(&xml)
            .unwrap_or_else(|e| panic!("exported BT.CPP XML does not import: {e}\n{xml}"));
        assert!(
            back.same_structure(tree),
            "BT.CPP round trip changed the tree:\n{xml}"
        );
        assert_eq!(
            btcpp::export(&back).ok().as_deref(),
            Some(xml.as_str()),
            "BT.CPP export is unstable"
        );
    }
}

/// MDSL text (`.mdsl` trees, the MDSL editor, the model's main sequence once compiled).
pub fn mdsl(data: &[u8]) {
    let text = text(data);
    if let Ok(tree) = mdsl::parse(&text) {
        round_trips(&tree, true);
    }
}

/// Mistreevous JSON definitions.
pub fn json_tree(data: &[u8]) {
    let text = text(data);
    if let Ok(tree) = json::import(&text) {
        round_trips(&tree, false);
    }
}

/// BehaviorTree.CPP v4 XML.
pub fn btcpp(data: &[u8]) {
    let text = text(data);
    if let Ok(tree) = btcpp::import(&text) {
        round_trips(&tree, false);
    }
}

/// A scene's `environment.json`: read, validate, write back, read again.
pub fn environment(data: &[u8]) {
    use crate::scene::{validate, Environment};
    let text = text(data);
    let Ok(env) = Environment::from_json_str(&text) else {
        return;
    };
    let _ = validate(&env);
    let _ = env.planner_view();
    let written = env.to_json_string();
    let back = Environment::from_json_str(&written)
        .unwrap_or_else(|e| panic!("a written environment does not read back: {e}\n{written}"));
    assert_eq!(
        back.to_json_string(),
        written,
        "environment write-read-write is unstable"
    );
}

/// An action definitions file (JSON5).
pub fn actions(data: &[u8]) {
    use crate::actions::ActionSet;
    let text = text(data);
    if let Ok(set) = ActionSet::from_json5(&text) {
        for d in set.definitions() {
            let _ = d.signature();
        }
        let _ = crate::planner::prompts::node_definitions_text(&set);
    }
}

/// A robot's skill mapping (`skills.json`).
pub fn skills(data: &[u8]) {
    let text = text(data);
    let _ = crate::sim::SkillMap::from_json_str(&text);
}

/// A robot description (URDF): read, then place every link at the rest positions.
pub fn urdf(data: &[u8]) {
    use crate::robot::RobotModel;
    let text = text(data);
    if let Ok(robot) = RobotModel::from_urdf(&text) {
        let q = robot.rest_positions();
        let _ = robot.link_poses(&nalgebra::Isometry3::identity(), &q);
    }
}

/// A model's planning reply: read it, compile it into the goal-check template, write the tree out; and the
/// same text as a model's answer to a visual question.
pub fn reply(data: &[u8]) {
    use crate::planner::{compile, parse_reply, parse_visual_answer};
    let text = text(data);
    if let Ok(reply) = parse_reply(&text) {
        if let Ok(tree) = compile(&reply, 3) {
            round_trips(&tree, true);
        }
    }
    let _ = parse_visual_answer(&text);
}

/// An execution trace (JSON lines): read, replay the states, write back, read again.
pub fn trace(data: &[u8]) {
    use crate::exec::Trace;
    let text = text(data);
    let Ok(trace) = Trace::from_jsonl(&text) else {
        return;
    };
    let last = trace.last_tick();
    for tick in [0, last / 2, last, last.saturating_add(1)] {
        let _ = trace.states_at(tick);
        let _ = trace.node_states_at(tick);
        let _ = trace.events_at(tick);
    }
    let written = trace.to_jsonl();
    let back = Trace::from_jsonl(&written)
        .unwrap_or_else(|e| panic!("a written trace does not read back: {e:?}\n{written}"));
    assert_eq!(back, trace, "trace round trip changed the trace");
}

/// What a model server sends back: a whole chat-completions body, the same bytes as a server-sent-events
/// stream (split where the first byte says, to exercise reassembly across chunks), an error body, and a
/// recording file of exchanges.
pub fn model(data: &[u8]) {
    use crate::model::{error_message, parse_completion, Recording};
    let _ = parse_completion(data, "fallback-model");
    let _ = error_message(data, "Bad Request");
    let split = data.first().map_or(0, |&b| b as usize).min(data.len());
    let _ = crate::model::fuzz_stream(&[&data[..split], &data[split..]]);
    if let Ok(rec) = Recording::from_json_str(&text(data)) {
        let written = rec.to_json_string();
        assert!(
            Recording::from_json_str(&written).is_ok(),
            "a written recording does not read back:\n{written}"
        );
    }
}

/// A scene's `experiment.json` (trial criteria).
pub fn experiment(data: &[u8]) {
    let text = text(data);
    let _ = crate::sim::Experiment::from_json_str(&text);
}

/// A scripted perception file (question -> answers).
pub fn perception(data: &[u8]) {
    let text = text(data);
    let _ = crate::sim::Scripted::from_json_str(&text);
}

/// A BehaviorTree.CPP FileLogger2 `.btlog` file (either layout): read, statistics and filters, then written
/// back in the current layout from the transitions read, which must read back as the same log.
pub fn btlog(data: &[u8]) {
    use crate::btlog::{read_btlog, write_btlog, LogSource};
    let Ok(log) = read_btlog(data) else {
        return;
    };
    let _ = log.stats(None, None, None);
    let mid = log.end() / 2.0;
    let _ = log.stats(Some("a"), Some(mid), Some(mid));
    let _ = log.filter(Some("/"), Some(0.0), Some(mid)).count();
    let _ = log.transitions.first().map(|t| t.to_json_line());
    let records = log
        .transitions
        .iter()
        .map(|t| ((t.t * 1e6).round() as u64, t.uid, t.to));
    let written = write_btlog(&log.xml, log.start_us as u64, records)
        .unwrap_or_else(|e| panic!("a log read does not write back: {e}"));
    let back =
        read_btlog(&written).unwrap_or_else(|e| panic!("a written log does not read back: {e}"));
    assert_eq!(back.source, LogSource::FileLogger2);
    assert_eq!(back.nodes, log.nodes, "log round trip changed the nodes");
    assert_eq!(
        back.transitions, log.transitions,
        "log round trip changed the transitions"
    );
    assert_eq!(back.start_us, log.start_us);
    assert!(back.truncated.is_none());
}

/// A BehaviorTree.CPP SqliteLogger `.db3` database (any bytes; those that do not start with SQLite's header
/// get it put in front, so the fuzzer reaches SQLite's page reading): every session read, statistics of each.
pub fn db3(data: &[u8]) {
    let owned;
    let bytes = if data.starts_with(crate::btlog::SQLITE_MAGIC) {
        data
    } else {
        owned = [crate::btlog::SQLITE_MAGIC.as_slice(), data].concat();
        &owned
    };
    if let Ok(logs) = crate::btlog::read(bytes) {
        for log in &logs {
            let _ = log.stats(None, None, None);
            let _ = log.filter(None, Some(0.0), None).count();
        }
    }
}

/// A Groot2 reply as captured (the 22-byte header frame, then the payload frame: the rest), checked against
/// a request of the type and id its header names; what decodes is written back and must read the same.
/// The same bytes also go through the request reader, the breakpoint notification reader, the MessagePack
/// reader and the served-tree reader. Native only (the Groot2 module is).
#[cfg(not(target_arch = "wasm32"))]
pub fn groot2(data: &[u8]) {
    use crate::groot2::protocol::{self as p, RequestHeader, RequestType};
    use crate::groot2::{msgpack, tree};
    let split = data.len().min(p::REPLY_HEADER_LEN);
    let frames: Vec<&[u8]> = if data.len() > split {
        vec![&data[..split], &data[split..]]
    } else {
        vec![data]
    };
    let _ = p::decode_request(&frames);
    let _ = p::decode_request(&[data]);
    let _ = p::decode_breakpoint_reached(&frames);
    let kind = data
        .get(1)
        .and_then(|&b| RequestType::from_byte(b))
        .unwrap_or(RequestType::Status);
    let id = match data.get(2..6) {
        Some(b) => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        None => 0,
    };
    let request = RequestHeader { kind, id };
    let _ = p::decode_reply(&frames[..1], &request);
    if let Ok(reply) = p::decode_reply(&frames, &request) {
        let payload = reply.payload.as_deref().unwrap_or_default();
        match kind {
            RequestType::FullTree => {
                if let Ok(xml) = p::decode_full_tree(payload) {
                    served_tree(&xml);
                }
            }
            RequestType::Status => {
                if let Ok(states) = p::decode_status(payload) {
                    assert_eq!(p::encode_status(&states), payload, "STATUS round trip");
                }
            }
            RequestType::GetTransitions => {
                if let Ok(ts) = p::decode_transitions(payload) {
                    assert_eq!(
                        p::encode_transitions(&ts),
                        payload,
                        "transitions round trip"
                    );
                }
            }
            RequestType::Blackboard => {
                if let Ok(b) = p::decode_blackboards(payload) {
                    let back = p::decode_blackboards(&p::encode_blackboards(&b))
                        .expect("written blackboards read back");
                    assert_eq!(back, b, "blackboard round trip");
                }
            }
            RequestType::HooksDump => {
                if let Ok(hooks) = p::decode_hooks(payload) {
                    for h in hooks {
                        assert_eq!(p::Hook::from_json(&h.to_json()), Ok(h), "hook round trip");
                    }
                }
            }
            RequestType::ToggleRecording => {
                let _ = p::decode_recording_start(payload);
            }
            _ => {}
        }
    }
    if let Ok(v) = msgpack::decode(data) {
        assert_eq!(
            msgpack::decode(&msgpack::encode(&v)).as_ref(),
            Ok(&v),
            "MessagePack round trip"
        );
    }
    served_tree(&text(data));
    let _ = tree::importable_xml(&text(data));
}

/// A served tree: uids and paths, the importable form and what the project reads from it, and the
/// annotation the server would serve, which must read back with the same nodes.
#[cfg(not(target_arch = "wasm32"))]
fn served_tree(xml: &str) {
    use crate::groot2::tree;
    if let Ok(served) = tree::parse_served_tree(xml) {
        let _ = served.paths();
        if let Ok(x) = tree::importable_xml(xml) {
            let _ = btcpp::import(&x);
        }
    }
    if let Ok(a) = tree::annotate(xml) {
        let back = tree::parse_served_tree(&a.xml)
            .unwrap_or_else(|e| panic!("an annotated tree does not read back: {e}\n{}", a.xml));
        assert_eq!(
            back.nodes.len(),
            a.nodes.len(),
            "annotated nodes:\n{}",
            a.xml
        );
    }
}

/// An entry function: takes any bytes, returns only when they are handled.
pub type Entry = fn(&[u8]);

/// Every entry, by the name of its fuzz target (and corpus folder).
#[cfg(not(target_arch = "wasm32"))]
pub const TARGETS: [(&str, Entry); 15] = [
    ("mdsl", mdsl),
    ("json_tree", json_tree),
    ("btcpp", btcpp),
    ("environment", environment),
    ("actions", actions),
    ("skills", skills),
    ("urdf", urdf),
    ("reply", reply),
    ("trace", trace),
    ("model", model),
    ("experiment", experiment),
    ("perception", perception),
    ("btlog", btlog),
    ("db3", db3),
    ("groot2", groot2),
];
/// The same without the native-only Groot2 entry.
#[cfg(target_arch = "wasm32")]
pub const TARGETS: [(&str, Entry); 14] = [
    ("mdsl", mdsl),
    ("json_tree", json_tree),
    ("btcpp", btcpp),
    ("environment", environment),
    ("actions", actions),
    ("skills", skills),
    ("urdf", urdf),
    ("reply", reply),
    ("trace", trace),
    ("model", model),
    ("experiment", experiment),
    ("perception", perception),
    ("btlog", btlog),
    ("db3", db3),
];
