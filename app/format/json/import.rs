//! Mistreevous JSON import: reads a definition into a tree with Mistreevous' validation rules, errors and
//! node spans pointing at the JSON text.

use super::spans;
use crate::format::{too_deep, LineIndex, ParseError, MAX_DEPTH};
use crate::tree::{Arg, Attributes, Call, Count, Guard, Node, NodeId, NodeKind, Span, Tree};
use serde_json::{Map, Value};
use std::collections::{HashMap, HashSet};

/// Reads a Mistreevous JSON definition (one root object or an array of roots) into a tree.
///
/// Nodes get spans pointing at their JSON objects, so later errors (verification, export) can name a line.
pub fn import(text: &str) -> Result<Tree, ParseError> {
    let value: Value = serde_json::from_str(text).map_err(|e| json_error(text, &e))?;
    let spans = spans::scan(text);
    let mut b = Builder {
        lines: LineIndex::new(text),
        tree: Tree::new(),
        roots: Vec::new(),
    };
    let top = spans.as_ref();
    let entries: Vec<(&Value, Option<&spans::SpanNode>, String)> = match &value {
        Value::Array(items) => items
            .iter()
            .enumerate()
            .map(|(i, v)| (v, spans::elem(top, i), format!("$[{i}]")))
            .collect(),
        Value::Object(_) => vec![(&value, top, "$".to_string())],
        _ => {
            return Err(b.error(
                top,
                "$",
                "expected a root node object or an array of root node objects",
            ))
        }
    };
    for (v, s, path) in entries {
        let id = b.node(v, s, &path, 0)?;
        b.tree.add_root(id);
    }
    b.check_roots(top)?;
    Ok(b.tree)
}

/// Converts a serde_json syntax error to a [`ParseError`] with a character column.
fn json_error(text: &str, e: &serde_json::Error) -> ParseError {
    let line = e.line().max(1);
    // serde_json counts the column in bytes; convert to characters on that line.
    let line_start = text
        .split_inclusive('\n')
        .take(line - 1)
        .map(str::len)
        .sum::<usize>();
    let rest = &text[line_start.min(text.len())..];
    let line_text = rest.split('\n').next().unwrap_or("");
    let mut byte_col = e.column().min(line_text.len());
    while !line_text.is_char_boundary(byte_col) {
        byte_col -= 1;
    }
    let col = line_text[..byte_col].chars().count().max(1);
    let msg = e.to_string();
    let msg = match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg,
    };
    ParseError::new(line as u32, col as u32, format!("malformed JSON: {msg}"))
}

/// A named root seen during import, for the duplicate and circular-reference checks.
struct RootInfo {
    id: Option<String>,
    span: Option<Span>,
    id_span: Option<Span>,
    /// Branch references in this root: name and the branch node's position.
    refs: Vec<(String, Option<Span>)>,
}

struct Builder<'t> {
    /// Line and column lookups in the text.
    lines: LineIndex<'t>,
    tree: Tree,
    roots: Vec<RootInfo>,
}

impl<'t> Builder<'t> {
    fn span_of(&self, s: Option<&spans::SpanNode>) -> Option<Span> {
        s.map(|s| {
            let (line, col) = self.lines.line_col(s.start);
            Span {
                line,
                col,
                start: s.start,
                end: s.end,
            }
        })
    }

    fn error(&self, s: Option<&spans::SpanNode>, path: &str, msg: &str) -> ParseError {
        let (line, col) = s.map(|s| self.lines.line_col(s.start)).unwrap_or((1, 1));
        ParseError::new(line, col, format!("{path}: {msg}"))
    }

    fn error_at(&self, span: Option<Span>, msg: String) -> ParseError {
        let (line, col) = span.map(|s| (s.line, s.col)).unwrap_or((1, 1));
        ParseError::new(line, col, msg)
    }

    /// Validates and builds one node (and its subtree); returns its id.
    fn node(
        &mut self,
        v: &Value,
        s: Option<&spans::SpanNode>,
        path: &str,
        depth: usize,
    ) -> Result<NodeId, ParseError> {
        let obj =
            match v {
                Value::Object(o) => o,
                _ => return Err(self.error(
                    s,
                    path,
                    "node definition is not an object or 'type' property is not a non-empty string",
                )),
            };
        let ty =
            match obj.get("type") {
                Some(Value::String(t)) if !t.is_empty() => t.as_str(),
                _ => return Err(self.error(
                    s,
                    path,
                    "node definition is not an object or 'type' property is not a non-empty string",
                )),
            };
        if depth >= MAX_DEPTH {
            return Err(self.error(
                s,
                path,
                &format!("nodes nested deeper than {MAX_DEPTH} levels are not supported"),
            ));
        }
        if depth == 0 && ty != "root" {
            return Err(self.error(
                s,
                path,
                &format!("expected root node at base of definition but got node of type '{ty}'"),
            ));
        }
        let prop = |key: &str| spans::prop(s, key);
        let kind = match ty {
            "root" => {
                if depth > 0 {
                    return Err(self.error(
                        s,
                        path,
                        "a root node cannot be the child of another node",
                    ));
                }
                let name =
                    match obj.get("id") {
                        None => None,
                        Some(Value::String(id)) if !id.is_empty() => Some(id.clone()),
                        Some(_) => return Err(self.error(
                            prop("id"),
                            path,
                            "expected non-empty string for 'id' property if defined for root node",
                        )),
                    };
                NodeKind::Root { name }
            }
            "sequence" => NodeKind::Sequence,
            "selector" => NodeKind::Selector,
            "parallel" => NodeKind::Parallel,
            "race" => NodeKind::Race,
            "all" => NodeKind::All,
            "lotto" => NodeKind::Lotto { weights: None },
            "repeat" => NodeKind::Repeat {
                iterations: self.count(obj, s, path, "iterations", "repeat", "iterations count")?,
            },
            "retry" => NodeKind::Retry {
                attempts: self.count(obj, s, path, "attempts", "retry", "attempts count")?,
            },
            "flip" => NodeKind::Flip,
            "succeed" => NodeKind::Succeed,
            "fail" => NodeKind::Fail,
            "action" | "condition" => {
                let name = match obj.get("call") {
                    Some(Value::String(c)) if !c.is_empty() => c.clone(),
                    _ => {
                        return Err(self.error(
                            prop("call").or(s),
                            path,
                            &format!("expected non-empty string for 'call' property of {ty} node"),
                        ))
                    }
                };
                let args = self.args(
                    obj.get("args"),
                    prop("args"),
                    path,
                    &format!("expected array for 'args' property if defined for {ty} node"),
                )?;
                let call = Call::new(name, args);
                if ty == "action" {
                    NodeKind::Action(call)
                } else {
                    NodeKind::Condition(call)
                }
            }
            "wait" => NodeKind::Wait {
                duration: self.count(obj, s, path, "duration", "wait", "duration value")?,
            },
            "branch" => {
                let reference = match obj.get("ref") {
                    Some(Value::String(r)) if !r.is_empty() => r.clone(),
                    _ => {
                        return Err(self.error(
                            prop("ref").or(s),
                            path,
                            "expected non-empty string for 'ref' property for branch node",
                        ))
                    }
                };
                for g in ["while", "until"] {
                    if obj.contains_key(g) {
                        return Err(self.error(
                            prop(g),
                            path,
                            &format!(
                                "guards should not be defined for branch nodes but guard '{g}' was defined"
                            ),
                        ));
                    }
                }
                for c in ["entry", "exit", "step"] {
                    if obj.contains_key(c) {
                        return Err(self.error(
                            prop(c),
                            path,
                            &format!(
                                "callbacks should not be defined for branch nodes but callback '{c}' was defined"
                            ),
                        ));
                    }
                }
                NodeKind::Branch { reference }
            }
            other => {
                return Err(self.error(
                    prop("type").or(s),
                    path,
                    &format!("unexpected node type of '{other}'"),
                ))
            }
        };

        // Shape checks before attributes, in Mistreevous' order.
        let family = kind.family();
        let children: Vec<(&Value, Option<&spans::SpanNode>, String)> = match family {
            crate::tree::Family::Decorator => match obj.get("child") {
                Some(c) => vec![(c, prop("child"), format!("{path}.child"))],
                None => {
                    return Err(self.error(
                        s,
                        path,
                        &format!("expected property 'child' to be defined for {ty} node"),
                    ))
                }
            },
            crate::tree::Family::Composite => match obj.get("children") {
                Some(Value::Array(items)) if !items.is_empty() => items
                    .iter()
                    .enumerate()
                    .map(|(i, c)| {
                        (
                            c,
                            spans::elem(prop("children"), i),
                            format!("{path}.children[{i}]"),
                        )
                    })
                    .collect(),
                _ => {
                    return Err(self.error(
                        prop("children").or(s),
                        path,
                        &format!("expected non-empty 'children' array to be defined for {ty} node"),
                    ))
                }
            },
            crate::tree::Family::Leaf => Vec::new(),
        };
        let kind = match kind {
            NodeKind::Lotto { .. } => NodeKind::Lotto {
                weights: self.weights(obj, prop("weights"), path, children.len())?,
            },
            k => k,
        };
        let attrs = self.attributes(obj, s, path, ty)?;

        let span = self.span_of(s);
        let id = self.tree.alloc(Node {
            kind,
            attrs,
            children: Vec::new(),
            parent: None,
            span,
        });
        if depth == 0 {
            let name = match &self.tree.node(id).kind {
                NodeKind::Root { name } => name.clone(),
                _ => None,
            };
            let id_span = self.span_of(prop("id"));
            self.roots.push(RootInfo {
                id: name,
                span,
                id_span,
                refs: Vec::new(),
            });
        }
        if let NodeKind::Branch { reference } = &self.tree.node(id).kind {
            let r = reference.clone();
            if let Some(root) = self.roots.last_mut() {
                root.refs.push((r, span));
            }
        }
        for (cv, cs, cpath) in children {
            let c = self.node(cv, cs, &cpath, depth + 1)?;
            self.tree.attach(id, c);
        }
        Ok(id)
    }

    /// Reads an optional count property (`iterations`, `attempts`, `duration`).
    fn count(
        &self,
        obj: &Map<String, Value>,
        s: Option<&spans::SpanNode>,
        path: &str,
        key: &str,
        ty: &str,
        what: &str,
    ) -> Result<Count, ParseError> {
        let at = spans::prop(s, key);
        let v = match obj.get(key) {
            None => return Ok(Count::Unbounded),
            Some(v) => v,
        };
        let err = |m: String| Err(self.error(at, path, &m));
        match v {
            Value::Array(items) => {
                let ints: Vec<Option<i128>> = items.iter().map(integer).collect();
                if ints.len() != 2 || ints.iter().any(Option::is_none) {
                    return err(format!(
                        "expected array containing two integer values for '{key}' property if defined for {ty} node"
                    ));
                }
                let (a, b) = (ints[0].expect("checked"), ints[1].expect("checked"));
                if a > MAX_COUNT || b > MAX_COUNT {
                    return err(format!("{ty} node {what}s larger than 2^53 are not supported"));
                }
                if a < 0 || b < 0 {
                    return err(format!(
                        "expected positive minimum and maximum {what} for '{key}' property if defined for {ty} node"
                    ));
                }
                if a > b {
                    return err(format!(
                        "expected minimum {what} that does not exceed the maximum for '{key}' property if defined for {ty} node"
                    ));
                }
                Ok(Count::Range(to_u64(a), to_u64(b)))
            }
            other => match integer(other) {
                Some(n) if n < 0 => err(format!(
                    "expected positive {what} for '{key}' property if defined for {ty} node"
                )),
                Some(n) if n > MAX_COUNT => {
                    err(format!("{ty} node {what}s larger than 2^53 are not supported"))
                }
                Some(n) => Ok(Count::Exactly(to_u64(n))),
                None => err(format!(
                    "expected integer value or array containing two integer values for '{key}' property if defined for {ty} node"
                )),
            },
        }
    }

    fn weights(
        &self,
        obj: &Map<String, Value>,
        at: Option<&spans::SpanNode>,
        path: &str,
        children: usize,
    ) -> Result<Option<Vec<u64>>, ParseError> {
        let v = match obj.get("weights") {
            None => return Ok(None),
            Some(v) => v,
        };
        let bad = || {
            self.error(
                at,
                path,
                "expected an array of positive integer weight values with a length matching the number of child nodes for 'weights' property if defined for lotto node",
            )
        };
        let items = match v {
            Value::Array(items) if items.len() == children => items,
            _ => return Err(bad()),
        };
        items
            .iter()
            .map(|w| match integer(w) {
                Some(n) if (0..=MAX_COUNT).contains(&n) => Ok(to_u64(n)),
                _ => Err(bad()),
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// Reads an optional `args` array.
    fn args(
        &self,
        v: Option<&Value>,
        at: Option<&spans::SpanNode>,
        path: &str,
        not_array: &str,
    ) -> Result<Vec<Arg>, ParseError> {
        let items = match v {
            None => return Ok(Vec::new()),
            Some(Value::Array(items)) => items,
            Some(_) => return Err(self.error(at, path, not_array)),
        };
        items
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let here = spans::elem(at, i);
                match a {
                    Value::Null => Ok(Arg::Null),
                    Value::Bool(b) => Ok(Arg::Bool(*b)),
                    Value::Number(n) => Ok(Arg::Number(n.as_f64().unwrap_or(f64::NAN))),
                    Value::String(s) => Ok(Arg::Str(s.clone())),
                    Value::Object(o) if o.len() == 1 && o.contains_key("$") => match &o["$"] {
                        Value::String(name) if !name.is_empty() => Ok(Arg::PropRef(name.clone())),
                        _ => Err(self.error(
                            here,
                            path,
                            &format!(
                                "argument {i}: an agent property reference {{\"$\": ...}} must name the property with a non-empty string"
                            ),
                        )),
                    },
                    _ => Err(self.error(
                        here,
                        path,
                        &format!(
                            "argument {i}: unsupported argument value; expected a string, number, boolean, null or an agent property reference {{\"$\": \"name\"}}"
                        ),
                    )),
                }
            })
            .collect()
    }

    fn attributes(
        &self,
        obj: &Map<String, Value>,
        s: Option<&spans::SpanNode>,
        path: &str,
        ty: &str,
    ) -> Result<Attributes, ParseError> {
        let mut attrs = Attributes::default();
        for name in ["while", "until", "entry", "exit", "step"] {
            let v = match obj.get(name) {
                None => continue,
                Some(v) => v,
            };
            let at = spans::prop(s, name);
            let o = match v {
                Value::Object(o) => o,
                _ => {
                    return Err(self.error(
                        at,
                        path,
                        &format!("expected attribute '{name}' to be an object for '{ty}' node"),
                    ))
                }
            };
            let call = match o.get("call") {
                Some(Value::String(c)) if !c.is_empty() => c.clone(),
                _ => {
                    return Err(self.error(
                        spans::prop(at, "call").or(at),
                        path,
                        &format!(
                            "expected 'call' property for attribute '{name}' to be a non-empty string for '{ty}' node"
                        ),
                    ))
                }
            };
            let args = self.args(
                o.get("args"),
                spans::prop(at, "args"),
                path,
                &format!(
                    "expected 'args' property for attribute '{name}' to be an array for '{ty}' node"
                ),
            )?;
            let call = Call::new(call, args);
            if name == "while" || name == "until" {
                let succeed_on_abort = match o.get("succeedOnAbort") {
                    None => false,
                    Some(Value::Bool(b)) => *b,
                    Some(_) => {
                        return Err(self.error(
                            spans::prop(at, "succeedOnAbort"),
                            path,
                            &format!(
                                "expected boolean for 'succeedOnAbort' property of attribute '{name}' for '{ty}' node"
                            ),
                        ))
                    }
                };
                let g = Guard {
                    call,
                    succeed_on_abort,
                };
                if name == "while" {
                    attrs.while_ = Some(g);
                } else {
                    attrs.until = Some(g);
                }
            } else {
                match name {
                    "entry" => attrs.entry = Some(call),
                    "exit" => attrs.exit = Some(call),
                    _ => attrs.step = Some(call),
                }
            }
        }
        Ok(attrs)
    }

    /// The whole-definition checks: exactly one unnamed root, unique names, no circular branch references.
    fn check_roots(&self, top: Option<&spans::SpanNode>) -> Result<(), ParseError> {
        let mains: Vec<&RootInfo> = self.roots.iter().filter(|r| r.id.is_none()).collect();
        if mains.len() != 1 {
            let at = mains
                .get(1)
                .and_then(|r| r.span)
                .or_else(|| self.span_of(top));
            return Err(self.error_at(
                at,
                "expected single root node without 'id' property defined to act as main root"
                    .into(),
            ));
        }
        let mut seen: HashSet<&str> = HashSet::new();
        for r in &self.roots {
            if let Some(id) = &r.id {
                if !seen.insert(id.as_str()) {
                    return Err(self.error_at(
                        r.id_span.or(r.span),
                        format!("multiple root nodes found with duplicate 'id' property value of '{id}'"),
                    ));
                }
            }
        }
        // Follow branch references from the main root, as Mistreevous' BehaviourTree does when it builds the
        // tree: every reference it reaches must name a root of this definition, without cycles.
        let main = self
            .roots
            .iter()
            .position(|r| r.id.is_none())
            .expect("one main root");
        self.follow(main)?;
        match too_deep(&self.tree) {
            Some(id) => Err(self.error_at(
                self.tree.node(id).span,
                format!(
                    "the tree nests deeper than {MAX_DEPTH} levels through the subtrees this branch reaches"
                ),
            )),
            None => Ok(()),
        }
    }

    /// Follows the references depth first from the root `main` (an index into `roots`) and reports the first
    /// one to an undefined root or back into the current path. Iterative, and each root is followed once: one
    /// whose references were all followed without an error reaches no cycle and no undefined root.
    fn follow(&self, main: usize) -> Result<(), ParseError> {
        let mut by_id: HashMap<&str, usize> = HashMap::new();
        for (i, r) in self.roots.iter().enumerate() {
            if let Some(id) = &r.id {
                by_id.entry(id.as_str()).or_insert(i);
            }
        }
        let mut done: HashSet<usize> = HashSet::new();
        let mut on_path: HashSet<usize> = HashSet::from([main]);
        let mut stack: Vec<(usize, usize)> = vec![(main, 0)];
        while let Some((root, i)) = stack.last_mut() {
            let root = *root;
            let Some((r, at)) = self.roots[root].refs.get(*i) else {
                done.insert(root);
                on_path.remove(&root);
                stack.pop();
                continue;
            };
            *i += 1;
            let Some(&sub) = by_id.get(r.as_str()) else {
                let msg = match self.roots[root].id.as_deref() {
                    Some(n) => format!(
                        "subtree '{n}' has branch node that references root node '{r}' which has not been defined"
                    ),
                    None => format!(
                        "primary tree has branch node that references root node '{r}' which has not been defined"
                    ),
                };
                return Err(self.error_at(*at, msg));
            };
            if on_path.contains(&sub) {
                let names: Vec<&str> = stack
                    .iter()
                    .map(|&(k, _)| k)
                    .chain(std::iter::once(sub))
                    .filter_map(|k| self.roots[k].id.as_deref())
                    .collect();
                return Err(self.error_at(
                    at.or(self.roots[sub].span),
                    format!(
                        "circular dependency found in branch node references: {}",
                        names.join(" => ")
                    ),
                ));
            }
            if done.contains(&sub) {
                continue;
            }
            on_path.insert(sub);
            stack.push((sub, 0));
        }
        Ok(())
    }
}

/// An integer JSON number (JavaScript `Math.floor(v) === v`), widened so negatives can be reported.
fn integer(v: &Value) -> Option<i128> {
    match v {
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                Some(i as i128)
            } else if let Some(u) = n.as_u64() {
                Some(u as i128)
            } else {
                let f = n.as_f64()?;
                (f.is_finite() && f == f.floor()).then_some(f as i128)
            }
        }
        _ => None,
    }
}

/// The largest count Mistreevous represents exactly (2^53); larger ones are refused, as the MDSL parser does.
const MAX_COUNT: i128 = 9_007_199_254_740_992;

fn to_u64(n: i128) -> u64 {
    n.clamp(0, u64::MAX as i128) as u64
}
