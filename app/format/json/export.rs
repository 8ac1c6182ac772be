//! Mistreevous JSON export: writes a tree as the definition Mistreevous' own MDSL-to-JSON conversion produces.

use crate::tree::{Arg, Attributes, Call, Count, Guard, NodeId, NodeKind, Tree};
use serde_json::{Map, Value};

/// Writes a tree as a Mistreevous JSON definition: a single root object when there is one root, an array of
/// root objects otherwise.
///
/// The tree is written as it is; a node missing its child (mid-edit) is written without one, and
/// non-finite numbers become `null`, as `JSON.stringify` writes them.
pub fn export(tree: &Tree) -> Value {
    let roots: Vec<Value> = tree.roots().iter().map(|&r| node_json(tree, r)).collect();
    if roots.len() == 1 {
        roots.into_iter().next().expect("one root")
    } else {
        Value::Array(roots)
    }
}

/// [`export`] as pretty-printed JSON text (two-space indentation).
pub fn export_string(tree: &Tree) -> String {
    serde_json::to_string_pretty(&export(tree)).expect("a JSON value always serializes")
}

fn node_json(tree: &Tree, id: NodeId) -> Value {
    let n = tree.node(id);
    let mut m = Map::new();
    m.insert("type".into(), n.kind.keyword().into());
    match &n.kind {
        NodeKind::Root { name: Some(name) } => {
            m.insert("id".into(), name.as_str().into());
        }
        NodeKind::Action(c) | NodeKind::Condition(c) => {
            m.insert("call".into(), c.name.as_str().into());
            m.insert("args".into(), args_json(&c.args));
        }
        NodeKind::Wait { duration } => count_json(&mut m, "duration", duration),
        NodeKind::Repeat { iterations } => count_json(&mut m, "iterations", iterations),
        NodeKind::Retry { attempts } => count_json(&mut m, "attempts", attempts),
        NodeKind::Lotto {
            weights: Some(weights),
        } => {
            m.insert(
                "weights".into(),
                Value::Array(weights.iter().map(|&w| w.into()).collect()),
            );
        }
        NodeKind::Branch { reference } => {
            m.insert("ref".into(), reference.as_str().into());
        }
        _ => {}
    }
    attrs_json(&mut m, &n.attrs);
    match n.kind.family() {
        crate::tree::Family::Composite => {
            let kids = n.children.iter().map(|&c| node_json(tree, c)).collect();
            m.insert("children".into(), Value::Array(kids));
        }
        crate::tree::Family::Decorator => {
            if let Some(&c) = n.children.first() {
                m.insert("child".into(), node_json(tree, c));
            }
        }
        crate::tree::Family::Leaf => {}
    }
    Value::Object(m)
}

fn count_json(m: &mut Map<String, Value>, key: &str, count: &Count) {
    match *count {
        Count::Unbounded => {}
        Count::Exactly(n) => {
            m.insert(key.into(), n.into());
        }
        Count::Range(a, b) => {
            m.insert(key.into(), Value::Array(vec![a.into(), b.into()]));
        }
    }
}

fn args_json(args: &[Arg]) -> Value {
    Value::Array(args.iter().map(arg_json).collect())
}

fn arg_json(a: &Arg) -> Value {
    match a {
        Arg::Null => Value::Null,
        Arg::Bool(b) => Value::Bool(*b),
        Arg::Number(n) => number_json(*n),
        Arg::Str(s) => Value::String(s.clone()),
        Arg::PropRef(name) => {
            let mut m = Map::new();
            m.insert("$".into(), name.as_str().into());
            Value::Object(m)
        }
    }
}

/// Integral values are written without a fraction (`3`, not `3.0`), as JavaScript writes them.
fn number_json(n: f64) -> Value {
    const SAFE: f64 = 9_007_199_254_740_992.0; // 2^53
    if n.is_finite() && n == n.trunc() && n.abs() <= SAFE {
        if n == 0.0 {
            // -0 is written as 0 by JSON.stringify.
            return Value::from(0i64);
        }
        Value::from(n as i64)
    } else {
        serde_json::Number::from_f64(n)
            .map(Value::Number)
            .unwrap_or(Value::Null)
    }
}

fn attrs_json(m: &mut Map<String, Value>, a: &Attributes) {
    let guard = |g: &Guard| {
        let mut o = Map::new();
        o.insert("call".into(), g.call.name.as_str().into());
        o.insert("args".into(), args_json(&g.call.args));
        o.insert("succeedOnAbort".into(), g.succeed_on_abort.into());
        Value::Object(o)
    };
    let callback = |c: &Call| {
        let mut o = Map::new();
        o.insert("call".into(), c.name.as_str().into());
        o.insert("args".into(), args_json(&c.args));
        Value::Object(o)
    };
    if let Some(g) = &a.while_ {
        m.insert("while".into(), guard(g));
    }
    if let Some(g) = &a.until {
        m.insert("until".into(), guard(g));
    }
    if let Some(c) = &a.entry {
        m.insert("entry".into(), callback(c));
    }
    if let Some(c) = &a.exit {
        m.insert("exit".into(), callback(c));
    }
    if let Some(c) = &a.step {
        m.insert("step".into(), callback(c));
    }
}
