//! Compiling a plan reply into the paper's goal-check template:
//!
//! ```text
//! root {
//!     selector {
//!         action [GoalCheck, ULTIMATE_GOAL, WHERE_TO_CHECK_GOAL]
//!         retry [N] {
//!             sequence {
//!                 sequence {
//!                     MAIN_SEQUENCE
//!                 }
//!                 action [GoalCheck, ULTIMATE_GOAL, WHERE_TO_CHECK_GOAL]
//!             }
//!         }
//!     }
//! }
//! ```
//!
//! MAIN_SEQUENCE is read as MDSL: one or more nodes without a root, or a full `root { ... }` (its child is
//! used, and its named roots are kept). Before parsing, what models add is tidied without moving any
//! character: a Markdown fence around the text, `//` comments, and arguments in single quotes
//! (`'cup'` reads as `"cup"`). A main sequence that is a single plain `sequence` is flattened (the
//! template already has one), and one that is a whole compiled template (the model echoed the tree it
//! was shown) gives back its own main sequence, so recompiling never nests templates.

use crate::format::mdsl;
use crate::tree::{Arg, Call, Count, Node, NodeId, NodeKind, Tree};
use std::fmt;

use super::PlanReply;

/// The retry count of the template when none is chosen (the paper's trees use 10).
pub const DEFAULT_RETRIES: u32 = 10;

/// The node the template calls to check the goal.
pub const GOAL_CHECK: &str = "GoalCheck";

/// Why a reply does not compile: the position is relative to the MAIN_SEQUENCE text (1-based; 0 when
/// the error is not about one place), and the message says so when printed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CompileError {
    /// 1-based line in MAIN_SEQUENCE; 0 when not about one place.
    pub line: u32,
    /// 1-based column in MAIN_SEQUENCE, in characters; 0 when not about one place.
    pub col: u32,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for CompileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(
                f,
                "MAIN_SEQUENCE line {}, column {}: {}",
                self.line, self.col, self.message
            )
        } else {
            write!(f, "MAIN_SEQUENCE: {}", self.message)
        }
    }
}

impl std::error::Error for CompileError {}

fn error(line: u32, col: u32, message: impl Into<String>) -> CompileError {
    CompileError {
        line,
        col,
        message: message.into(),
    }
}

/// Blanks (with spaces, keeping every other character in place) a Markdown fence around the text, `//`
/// comments outside strings, turns single-quoted arguments into double-quoted ones, and puts the comma
/// back between two arguments written without one (`"arg2" "arg3"`, as the paper's examples write them)
/// in place of the first space between them.
fn tidy(text: &str) -> String {
    let mut lines: Vec<String> = text.split('\n').map(str::to_string).collect();
    // A fence: the first non-blank line opens with ``` and a later line is ``` alone.
    if let Some(first) = lines.iter().position(|l| !l.trim().is_empty()) {
        if lines[first].trim_start().starts_with("```") {
            lines[first] = blank(&lines[first]);
            if let Some(last) = lines.iter().rposition(|l| l.trim() == "```") {
                if last > first {
                    lines[last] = blank(&lines[last]);
                }
            }
        }
    }
    let mut out = String::with_capacity(text.len());
    let mut in_string = false;
    let mut in_block = false;
    // How deep inside `[...]` the text is (outside strings and comments).
    let mut brackets = 0usize;
    for (li, line) in lines.iter().enumerate() {
        if li > 0 {
            out.push('\n');
        }
        let chars: Vec<char> = line.chars().collect();
        let mut i = 0;
        let mut prev_sig: Option<char> = None;
        while i < chars.len() {
            let c = chars[i];
            let next = chars.get(i + 1).copied();
            if in_block {
                out.push(c);
                if c == '*' && next == Some('/') {
                    out.push('/');
                    i += 2;
                    in_block = false;
                    continue;
                }
                i += 1;
                continue;
            }
            if in_string {
                out.push(c);
                if c == '\\' && next == Some('"') {
                    out.push('"');
                    i += 2;
                    continue;
                }
                if c == '"' {
                    in_string = false;
                    i += 1;
                    prev_sig = Some('"');
                    if missing_comma(&chars, i, brackets) {
                        out.push(',');
                        prev_sig = Some(',');
                        i += 1;
                    }
                    continue;
                }
                i += 1;
                continue;
            }
            match c {
                '"' => {
                    in_string = true;
                    out.push(c);
                }
                '[' => {
                    brackets += 1;
                    out.push(c);
                }
                ']' => {
                    brackets = brackets.saturating_sub(1);
                    out.push(c);
                }
                '/' if next == Some('*') => {
                    in_block = true;
                    out.push_str("/*");
                    i += 2;
                    continue;
                }
                '/' if next == Some('/') => {
                    for _ in i..chars.len() {
                        out.push(' ');
                    }
                    break;
                }
                '\'' if matches!(prev_sig, Some('[') | Some(',') | Some('(')) => {
                    let close = chars[i + 1..].iter().position(|&x| x == '\'');
                    match close {
                        Some(k) if !chars[i + 1..i + 1 + k].contains(&'"') => {
                            out.push('"');
                            out.extend(&chars[i + 1..i + 1 + k]);
                            out.push('"');
                            prev_sig = Some('"');
                            i += k + 2;
                            if missing_comma(&chars, i, brackets) {
                                out.push(',');
                                prev_sig = Some(',');
                                i += 1;
                            }
                            continue;
                        }
                        _ => out.push(c),
                    }
                }
                c => out.push(c),
            }
            if !c.is_whitespace() {
                prev_sig = Some(c);
            }
            i += 1;
        }
    }
    out
}

/// Whether `chars[i]` is a space or tab between a string argument that just closed and the next one
/// opening (inside `[...]`, no comma between them).
fn missing_comma(chars: &[char], i: usize, brackets: usize) -> bool {
    brackets > 0
        && chars.get(i).is_some_and(|c| *c == ' ' || *c == '\t')
        && matches!(
            chars[i..].iter().find(|c| !c.is_whitespace()),
            Some('"') | Some('\'')
        )
}

fn blank(line: &str) -> String {
    line.chars().map(|_| ' ').collect()
}

/// Whether the first word of the text (after white space and `/* */` comments) is `root`.
fn starts_with_root(text: &str) -> bool {
    let mut t = text.trim_start();
    while let Some(rest) = t.strip_prefix("/*") {
        t = match rest.find("*/") {
            Some(k) => rest[k + 2..].trim_start(),
            None => "",
        };
    }
    let word: String = t.chars().take_while(|c| c.is_ascii_alphabetic()).collect();
    word.eq_ignore_ascii_case("root")
}

/// The main sequence of a compiled template at `id` (selector { GoalCheck, retry { sequence { sequence
/// { ... }, GoalCheck } } }), if it is one.
fn template_inner(tree: &Tree, id: NodeId) -> Option<Vec<NodeId>> {
    let is_goal = |n: NodeId| {
        tree.get(n)
            .and_then(|x| x.kind.call())
            .is_some_and(|c| c.name == GOAL_CHECK)
    };
    let n = tree.get(id)?;
    if n.kind != NodeKind::Selector || n.children.len() != 2 || !is_goal(n.children[0]) {
        return None;
    }
    let retry = tree.get(n.children[1])?;
    if !matches!(retry.kind, NodeKind::Retry { .. }) {
        return None;
    }
    let seq = tree.get(*retry.children.first()?)?;
    if seq.kind != NodeKind::Sequence || seq.children.len() != 2 || !is_goal(seq.children[1]) {
        return None;
    }
    let inner = tree.get(seq.children[0])?;
    (inner.kind == NodeKind::Sequence && inner.attrs.is_empty()).then(|| inner.children.clone())
}

/// Turns model-written free text into an MDSL string argument that reads back unchanged: double quotes
/// become single ones, comment markers and backslashes are broken up, line breaks become spaces.
fn text_arg(s: &str) -> String {
    let words = s.split_whitespace().collect::<Vec<_>>().join(" ");
    let mut out = String::with_capacity(words.len());
    let mut prev = ' ';
    for c in words.chars() {
        let c = match c {
            '"' => '\'',
            '\\' => '/',
            c => c,
        };
        if (prev == '/' && c == '*') || (prev == '*' && c == '/') {
            out.push(' ');
        }
        out.push(c);
        prev = c;
    }
    out
}

/// Parses MAIN_SEQUENCE and returns the parsed tree, the nodes of the main sequence, and the named roots.
fn read_main(text: &str) -> Result<(Tree, Vec<NodeId>, Vec<NodeId>), CompileError> {
    let tidied = tidy(text);
    if tidied.trim().is_empty() {
        return Err(error(0, 0, "it is empty"));
    }
    let full = starts_with_root(&tidied);
    const OFFSET: u32 = 2;
    let source = if full {
        tidied.clone()
    } else {
        format!("root {{\nsequence {{\n{tidied}\n}}\n}}\n")
    };
    let lines = tidied.split('\n').count() as u32;
    let last_len = tidied
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count() as u32)
        .unwrap_or(0);
    let parsed = mdsl::parse(&source).map_err(|e| {
        if full {
            return error(e.line, e.col, e.message);
        }
        let (line, col) = if e.line <= OFFSET {
            (1, 1)
        } else if e.line - OFFSET > lines {
            (lines, last_len + 1)
        } else {
            (e.line - OFFSET, e.col)
        };
        let message = if e.line <= OFFSET && e.message.contains("at least one child") {
            "it holds no nodes".to_string()
        } else {
            e.message
        };
        error(line, col, message)
    })?;
    let Some(main) = parsed.main_root() else {
        return Err(error(
            0,
            0,
            "it has only named roots: the main sequence needs an unnamed root or plain nodes",
        ));
    };
    let Some(&child) = parsed.children(main).first() else {
        return Err(error(0, 0, "its root has no child"));
    };
    let mut nodes = if full {
        vec![child]
    } else {
        parsed.children(child).to_vec()
    };
    if let [only] = nodes.as_slice() {
        let only = *only;
        if let Some(inner) = template_inner(&parsed, only) {
            nodes = inner;
        } else if parsed
            .get(only)
            .is_some_and(|n| n.kind == NodeKind::Sequence && n.attrs.is_empty())
        {
            nodes = parsed.children(only).to_vec();
        }
    }
    if nodes.is_empty() {
        return Err(error(0, 0, "it holds no nodes"));
    }
    let named: Vec<NodeId> = parsed
        .roots()
        .iter()
        .copied()
        .filter(|&r| r != main)
        .collect();
    Ok((parsed, nodes, named))
}

/// Compiles a reply into the template with `retry [retries]`; the tree's positions are those of its
/// canonical MDSL text ([`mdsl::print`]). Errors in MAIN_SEQUENCE carry line and column relative to it.
pub fn compile(reply: &PlanReply, retries: u32) -> Result<Tree, CompileError> {
    let goal = text_arg(&reply.ultimate_goal);
    let place = text_arg(&reply.where_to_check_goal);
    if goal.is_empty() {
        return Err(CompileError {
            line: 0,
            col: 0,
            message: "ULTIMATE_GOAL is empty".into(),
        });
    }
    if place.is_empty() {
        return Err(CompileError {
            line: 0,
            col: 0,
            message: "WHERE_TO_CHECK_GOAL is empty".into(),
        });
    }
    let (parsed, nodes, named) = read_main(&reply.main_sequence)?;
    let goal_check = || {
        Node::new(NodeKind::Action(Call::new(
            GOAL_CHECK,
            vec![Arg::Str(goal.clone()), Arg::Str(place.clone())],
        )))
    };
    let mut t = Tree::new();
    let root = t.alloc(Node::new(NodeKind::Root { name: None }));
    t.add_root(root);
    let selector = t.alloc(Node::new(NodeKind::Selector));
    t.attach(root, selector);
    let first_check = t.alloc(goal_check());
    t.attach(selector, first_check);
    let retry = t.alloc(Node::new(NodeKind::Retry {
        attempts: Count::Exactly(u64::from(retries)),
    }));
    t.attach(selector, retry);
    let outer = t.alloc(Node::new(NodeKind::Sequence));
    t.attach(retry, outer);
    let inner = t.alloc(Node::new(NodeKind::Sequence));
    t.attach(outer, inner);
    for n in nodes {
        let copy = t.graft(&parsed, n);
        t.attach(inner, copy);
    }
    let last_check = t.alloc(goal_check());
    t.attach(outer, last_check);
    for r in named {
        let copy = t.graft(&parsed, r);
        t.add_root(copy);
    }
    if let Some((_, why)) = mdsl::unprintable(&t) {
        return Err(error(0, 0, why));
    }
    let text = mdsl::print(&t);
    mdsl::parse(&text).map_err(|e| {
        error(
            0,
            0,
            format!("the compiled tree does not read back as MDSL: {e}"),
        )
    })
}
