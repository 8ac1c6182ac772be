//! The canonical MDSL layout: one node a line, four-space indents, lower-case keywords, attributes in the
//! order while, until, entry, step, exit, and a blank line between roots. Canonical text is a fixed point of
//! parse-then-print.

use super::lexer::encode_string;
use crate::tree::{Arg, Attributes, Call, Count, Family, NodeId, NodeKind, Tree};
use std::fmt::Write;

/// Prints every root of the tree in source order.
pub fn print(tree: &Tree) -> String {
    let mut out = String::new();
    for (i, &r) in tree.roots().iter().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        print_node(tree, r, 0, &mut out);
    }
    out
}

/// Prints one subtree at the given indent depth (for showing a fragment, e.g. a model's main sequence).
pub fn print_subtree(tree: &Tree, id: NodeId, depth: usize) -> String {
    let mut out = String::new();
    print_node(tree, id, depth, &mut out);
    out
}

/// The head of a node as it stands on its line: keyword, arguments and attributes, without braces.
pub fn node_head(tree: &Tree, id: NodeId) -> String {
    let mut out = String::new();
    if let Some(n) = tree.get(id) {
        head(&n.kind, &n.attrs, &mut out);
    }
    out
}

fn print_node(tree: &Tree, id: NodeId, depth: usize, out: &mut String) {
    let Some(n) = tree.get(id) else { return };
    for _ in 0..depth {
        out.push_str("    ");
    }
    head(&n.kind, &n.attrs, out);
    if n.kind.family() == Family::Leaf {
        out.push('\n');
        return;
    }
    out.push_str(" {\n");
    for &c in &n.children {
        print_node(tree, c, depth + 1, out);
    }
    for _ in 0..depth {
        out.push_str("    ");
    }
    out.push_str("}\n");
}

fn head(kind: &NodeKind, attrs: &Attributes, out: &mut String) {
    out.push_str(kind.keyword());
    match kind {
        NodeKind::Root { name: Some(n) } => {
            let _ = write!(out, " [{n}]");
        }
        NodeKind::Lotto { weights: Some(w) } => {
            out.push_str(" [");
            for (i, x) in w.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                let _ = write!(out, "{x}");
            }
            out.push(']');
        }
        NodeKind::Repeat { iterations: c }
        | NodeKind::Retry { attempts: c }
        | NodeKind::Wait { duration: c } => match c {
            Count::Unbounded => {}
            Count::Exactly(n) => {
                let _ = write!(out, " [{n}]");
            }
            Count::Range(a, b) => {
                let _ = write!(out, " [{a}, {b}]");
            }
        },
        NodeKind::Action(c) | NodeKind::Condition(c) => {
            out.push(' ');
            call(c, '[', ']', out);
        }
        NodeKind::Branch { reference } => {
            let _ = write!(out, " [{reference}]");
        }
        _ => {}
    }
    if let Some(g) = &attrs.while_ {
        out.push_str(" while");
        call(&g.call, '(', ')', out);
        if g.succeed_on_abort {
            out.push_str(" then succeed");
        }
    }
    if let Some(g) = &attrs.until {
        out.push_str(" until");
        call(&g.call, '(', ')', out);
        if g.succeed_on_abort {
            out.push_str(" then succeed");
        }
    }
    for (name, c) in [
        ("entry", &attrs.entry),
        ("step", &attrs.step),
        ("exit", &attrs.exit),
    ] {
        if let Some(c) = c {
            out.push(' ');
            out.push_str(name);
            call(c, '(', ')', out);
        }
    }
}

fn call(c: &Call, open: char, close: char, out: &mut String) {
    out.push(open);
    out.push_str(&c.name);
    for a in &c.args {
        out.push_str(", ");
        arg(a, out);
    }
    out.push(close);
}

fn arg(a: &Arg, out: &mut String) {
    match a {
        Arg::Str(s) => match encode_string(s) {
            Some(lit) => out.push_str(&lit),
            // Not expressible in MDSL; [`unprintable`] tells callers before they rely on the text.
            None => {
                let _ = write!(out, "{a}");
            }
        },
        _ => {
            let _ = write!(out, "{a}");
        }
    }
}

/// The first node whose arguments MDSL cannot express so that Mistreevous reads them back unchanged (a
/// string with two quotes, a trailing backslash or a comment marker), with a message; `None` when the
/// whole tree prints faithfully.
pub fn unprintable(tree: &Tree) -> Option<(NodeId, String)> {
    for id in tree.all_preorder() {
        let n = tree.node(id);
        let mut calls: Vec<&Call> = Vec::new();
        if let Some(c) = n.kind.call() {
            calls.push(c);
        }
        calls.extend(n.attrs.while_.as_ref().map(|g| &g.call));
        calls.extend(n.attrs.until.as_ref().map(|g| &g.call));
        calls.extend(n.attrs.entry.iter());
        calls.extend(n.attrs.exit.iter());
        calls.extend(n.attrs.step.iter());
        for c in calls {
            for a in &c.args {
                if let Arg::Str(s) = a {
                    if encode_string(s).is_none() {
                        return Some((
                            id,
                            format!(
                                "{}: the string {s:?} cannot be written in MDSL (Mistreevous reads only the first \\\" of a string, keeps other backslashes, and strips /* */ even inside strings)",
                                n.kind.label()
                            ),
                        ));
                    }
                }
            }
        }
    }
    None
}
