//! The MDSL parser: accepts and rejects what Mistreevous 4.3 accepts and rejects, with line and column.
//!
//! It follows `convertMDSLToJSON` + `validateMDSLDefinition` + the tree build step of Mistreevous: the same
//! token rules, argument rules, node rules and root/branch checks, reported at the offending token.

use super::lexer::{js_number, tokenise, TokKind, Token};
use crate::format::{line_col, too_deep, ParseError, MAX_DEPTH};
use crate::tree::{
    Arg, Attributes, Call, Count, Family, Guard, Node, NodeId, NodeKind, Span, Tree,
};
use std::collections::{HashMap, HashSet};

/// What follows a node's own arguments: attributes and `{` (composites, decorators, roots), attributes only
/// (leaves), or nothing (branches).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Tail {
    Block,
    Leaf,
    Bare,
}

/// An argument as written, before the node decides what it accepts.
#[derive(Debug, Clone)]
enum RawArg {
    Value(Arg),
    /// A number Mistreevous does not call an integer (`1.5`, `1e2`, `Infinity`).
    NonInteger(f64),
    Ident(String),
}

struct Parser<'a> {
    text: &'a str,
    toks: Vec<Token<'a>>,
    pos: usize,
    tree: Tree,
    /// The byte offsets of the text's newlines.
    newlines: Vec<usize>,
    /// Where the last node's line and column were computed (byte offset, newlines before it, column), so
    /// spans are found with a running count instead of rescanning the text from the start for every node.
    cursor: (usize, usize, u32),
    /// A reusable buffer for argument lists.
    arg_buf: Vec<(RawArg, usize)>,
    /// Whether any branch node was read (otherwise there are no references to follow).
    has_branches: bool,
}

/// The largest count Mistreevous represents exactly (2^53).
const MAX_COUNT: f64 = 9_007_199_254_740_992.0;

/// Parses an MDSL definition; see the module docs for what is checked.
pub fn parse(text: &str) -> Result<Tree, ParseError> {
    let lexed = tokenise(text)?;
    let mut p = Parser {
        text,
        toks: lexed.tokens,
        newlines: lexed.newlines,
        pos: 0,
        tree: Tree::new(),
        cursor: (0, 0, 1),
        arg_buf: Vec::new(),
        has_branches: false,
    };
    p.check_scopes()?;
    p.nodes()?;
    p.check_roots()?;
    Ok(p.tree)
}

impl<'a> Parser<'a> {
    fn err_at(&self, tok: usize, msg: impl Into<String>) -> ParseError {
        let offset = self
            .toks
            .get(tok)
            .map(|t| t.start)
            .unwrap_or(self.text.len());
        let (l, c) = line_col(self.text, offset);
        ParseError::new(l, c, msg)
    }

    /// `line_col(self.text, offset)`, counted on from the previous call when `offset` lies after it.
    fn line_col_at(&mut self, offset: usize) -> (u32, u32) {
        let (at, before, col) = self.cursor;
        if offset < at || offset > self.text.len() || !self.text.is_char_boundary(offset) {
            return line_col(self.text, offset);
        }
        let mut k = before;
        while self.newlines.get(k).is_some_and(|&nl| nl < offset) {
            k += 1;
        }
        let col = if k == before {
            col + count_chars(&self.text[at..offset])
        } else {
            1 + count_chars(&self.text[self.newlines[k - 1] + 1..offset])
        };
        self.cursor = (offset, k, col);
        (k as u32 + 1, col)
    }

    fn err_node(&self, id: NodeId, msg: impl Into<String>) -> ParseError {
        let span = self.tree.get(id).and_then(|n| n.span).unwrap_or_default();
        ParseError::new(span.line.max(1), span.col.max(1), msg)
    }

    /// Mistreevous counts braces before anything else.
    fn check_scopes(&self) -> Result<(), ParseError> {
        if self.toks.len() < 3 {
            return Err(self.err_at(
                self.toks.len(),
                "invalid token count: a definition needs at least 'root {' and '}'",
            ));
        }
        let mut open: Vec<usize> = Vec::new();
        let mut extra_close = None;
        let (mut opens, mut closes) = (0usize, 0usize);
        for (i, t) in self.toks.iter().enumerate() {
            if t.is('{') {
                opens += 1;
                open.push(i);
            } else if t.is('}') {
                closes += 1;
                if open.pop().is_none() && extra_close.is_none() {
                    extra_close = Some(i);
                }
            }
        }
        if opens != closes {
            let at = if closes > opens {
                extra_close.unwrap_or(self.toks.len())
            } else {
                *open.last().unwrap_or(&0)
            };
            return Err(self.err_at(
                at,
                format!("scope character mismatch: {opens} '{{' but {closes} '}}'"),
            ));
        }
        Ok(())
    }

    fn nodes(&mut self) -> Result<(), ParseError> {
        // The open nodes, each with its family and where its children start in `kids`: the children of open
        // nodes are collected there and handed to the node, in one allocation of the right size, when it
        // closes.
        let mut stack: Vec<(NodeId, Family, usize)> = Vec::new();
        let mut kids: Vec<NodeId> = Vec::new();
        while self.pos < self.toks.len() {
            let at = self.pos;
            let tok = &self.toks[at];
            if tok.is('}') {
                self.pos += 1;
                let Some((id, _, first)) = stack.pop() else {
                    return Err(self.err_at(at, "unexpected '}' outside of any node"));
                };
                let end = self.toks[at].end;
                let children: Vec<NodeId> = kids.drain(first..).collect();
                if let Some(n) = self.tree.get_mut(id) {
                    n.children = children;
                    if let Some(span) = n.span.as_mut() {
                        span.end = end;
                    }
                }
                self.validate_popped(id)?;
                continue;
            }
            let keyword = match tok.kind {
                TokKind::Word(w) => node_keyword(w),
                _ => return Err(self.err_at(at, format!("unexpected token: {}", tok.text()))),
            };
            self.pos += 1;
            // The node's own arguments, then (all but branches) its attributes, then (composites and
            // decorators) its opening brace. The node is built once, at the end: nodes are large to move.
            let (kind, tail) = match keyword {
                "root" => (self.root_kind()?, Tail::Block),
                "succeed" => (NodeKind::Succeed, Tail::Block),
                "fail" => (NodeKind::Fail, Tail::Block),
                "flip" => (NodeKind::Flip, Tail::Block),
                "sequence" => (NodeKind::Sequence, Tail::Block),
                "selector" => (NodeKind::Selector, Tail::Block),
                "parallel" => (NodeKind::Parallel, Tail::Block),
                "race" => (NodeKind::Race, Tail::Block),
                "all" => (NodeKind::All, Tail::Block),
                "repeat" | "retry" => (self.counted_kind(keyword)?, Tail::Block),
                "lotto" => (self.lotto_kind()?, Tail::Block),
                "action" | "condition" => (self.call_kind(keyword)?, Tail::Leaf),
                "wait" => (self.wait_kind()?, Tail::Leaf),
                "branch" => {
                    self.has_branches = true;
                    (self.branch_kind()?, Tail::Bare)
                }
                _ => {
                    return Err(self.err_at(
                        at,
                        format!("unexpected token: {}", tok_text(&self.toks[at])),
                    ))
                }
            };
            let attrs = match tail {
                Tail::Bare => Attributes::default(),
                Tail::Leaf | Tail::Block => self.attributes()?,
            };
            if tail == Tail::Block {
                self.expect_open()?;
            }
            if stack.len() >= MAX_DEPTH {
                return Err(self.err_at(
                    at,
                    format!("nodes nested deeper than {MAX_DEPTH} levels are not supported"),
                ));
            }
            let (l, c) = self.line_col_at(self.toks[at].start);
            let end = self.toks[self.pos - 1].end;
            let is_root = matches!(kind, NodeKind::Root { .. });
            let family = kind.family();
            let parent = if is_root {
                if !stack.is_empty() {
                    return Err(self.err_at(at, "a root node cannot be the child of another node"));
                }
                None
            } else {
                let Some(&(parent, parent_family, first)) = stack.last() else {
                    return Err(self.err_at(at, "expected root node at base of definition"));
                };
                if parent_family == Family::Decorator && kids.len() > first {
                    return Err(self.err_at(
                        at,
                        format!(
                            "a decorator node must only have a single child node ('{}' already has one)",
                            self.tree.node(parent).kind.keyword()
                        ),
                    ));
                }
                Some(parent)
            };
            let id = self.tree.alloc(Node {
                kind,
                attrs,
                children: Vec::new(),
                parent,
                span: Some(Span {
                    line: l,
                    col: c,
                    start: self.toks[at].start,
                    end,
                }),
            });
            if is_root {
                self.tree.add_root(id);
            } else {
                kids.push(id);
            }
            if family != Family::Leaf {
                stack.push((id, family, kids.len()));
            }
        }
        if let Some(&(open, _, _)) = stack.last() {
            return Err(self.err_node(open, "unexpected end of definition: node is not closed"));
        }
        Ok(())
    }

    fn validate_popped(&self, id: NodeId) -> Result<(), ParseError> {
        let n = self.tree.node(id);
        let kw = n.kind.keyword();
        match n.kind.family() {
            Family::Decorator if n.children.is_empty() => {
                return Err(self.err_node(
                    id,
                    format!("a {kw} node must have a single child node defined"),
                ))
            }
            Family::Composite if n.children.is_empty() => {
                return Err(self.err_node(
                    id,
                    format!("a {kw} node must have at least a single child node defined"),
                ))
            }
            _ => {}
        }
        if let NodeKind::Lotto { weights: Some(w) } = &n.kind {
            if w.len() != n.children.len() {
                return Err(self.err_node(
                    id,
                    format!(
                        "expected a number of weight arguments matching the number of child nodes for lotto node ({} weights, {} children)",
                        w.len(),
                        n.children.len()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Reads `[a, b, ...]` or `(a, b, ...)` if one opens here; returns the arguments with token indices.
    fn args(&mut self) -> Result<Vec<(RawArg, usize)>, ParseError> {
        let mut out = Vec::new();
        self.args_into(&mut out)?;
        Ok(out)
    }

    /// [`Parser::args`], appending to `out` (which the caller clears), so that a buffer can be reused.
    fn args_into(&mut self, out: &mut Vec<(RawArg, usize)>) -> Result<(), ParseError> {
        let close = match self.toks.get(self.pos) {
            Some(t) if t.is('[') => ']',
            Some(t) if t.is('(') => ')',
            _ => return Ok(()),
        };
        self.pos += 1;
        let first = self.pos;
        while self.pos < self.toks.len() && !self.toks[self.pos].is(close) {
            self.pos += 1;
        }
        out.reserve((self.pos - first).div_ceil(2));
        for i in first..self.pos {
            let t = &self.toks[i];
            if (i - first).is_multiple_of(2) {
                out.push((raw_arg(t), i));
            } else if !t.is(',') {
                return Err(self.err_at(
                    i,
                    format!(
                        "invalid argument list, expected ',' or '{close}' but got '{}'",
                        t.text()
                    ),
                ));
            }
        }
        if self.pos >= self.toks.len() {
            return Err(self.err_at(
                self.pos,
                format!("unexpected end of definition: argument list has no closing '{close}'"),
            ));
        }
        self.pos += 1;
        Ok(())
    }

    fn expect_open(&mut self) -> Result<(), ParseError> {
        match self.toks.get(self.pos) {
            Some(t) if t.is('{') => {
                self.pos += 1;
                Ok(())
            }
            Some(t) => Err(self.err_at(
                self.pos,
                format!(
                    "unexpected token found. Expected '{{' but got '{}'",
                    t.text()
                ),
            )),
            None => Err(self.err_at(self.pos, "unexpected end of definition: expected '{'")),
        }
    }

    fn attributes(&mut self) -> Result<Attributes, ParseError> {
        let mut attrs = Attributes::default();
        while let Some(TokKind::Word(w)) = self.toks.get(self.pos).map(|t| &t.kind) {
            let Some(name) = attribute_keyword(w) else {
                break;
            };
            let at = self.pos;
            let taken = match name {
                "while" => attrs.while_.is_some(),
                "until" => attrs.until.is_some(),
                "entry" => attrs.entry.is_some(),
                "exit" => attrs.exit.is_some(),
                _ => attrs.step.is_some(),
            };
            if taken {
                return Err(self.err_at(
                    at,
                    format!(
                        "duplicate attribute '{}' found for node",
                        name.to_uppercase()
                    ),
                ));
            }
            self.pos += 1;
            let args = self.args()?;
            let mut it = args.into_iter();
            let call_name = match it.next() {
                Some((RawArg::Ident(n), _)) => n,
                Some((_, i)) => {
                    return Err(self.err_at(
                        i,
                        "expected agent function or registered function name identifier argument for attribute",
                    ))
                }
                None => {
                    return Err(self.err_at(
                        at,
                        format!("expected agent function or registered function name identifier argument for attribute '{name}'"),
                    ))
                }
            };
            let mut call_args = Vec::with_capacity(it.len());
            for (a, i) in it {
                call_args.push(self.value_arg(a, i, "attribute", "")?);
            }
            let call = Call::new(call_name, call_args);
            match name {
                "while" | "until" => {
                    let mut succeed_on_abort = false;
                    if self.toks.get(self.pos).is_some_and(|t| t.is_word("then")) {
                        self.pos += 1;
                        match self.toks.get(self.pos) {
                            Some(t) if t.is_word("succeed") => succeed_on_abort = true,
                            Some(t) if t.is_word("fail") => {}
                            Some(t) => {
                                return Err(self.err_at(
                                    self.pos,
                                    format!(
                                        "unexpected token found. Expected 'succeed' or 'fail' but got '{}'",
                                        t.text()
                                    ),
                                ))
                            }
                            None => {
                                return Err(self.err_at(
                                    self.pos,
                                    "unexpected end of definition: expected 'succeed' or 'fail'",
                                ))
                            }
                        }
                        self.pos += 1;
                    }
                    let g = Guard {
                        call,
                        succeed_on_abort,
                    };
                    if name == "while" {
                        attrs.while_ = Some(g);
                    } else {
                        attrs.until = Some(g);
                    }
                }
                "entry" => attrs.entry = Some(call),
                "exit" => attrs.exit = Some(call),
                _ => attrs.step = Some(call),
            }
        }
        Ok(attrs)
    }

    /// The argument as a value; `what` and `suffix` name, in the error, what it is an argument of.
    fn value_arg(&self, a: RawArg, i: usize, what: &str, suffix: &str) -> Result<Arg, ParseError> {
        match a {
            RawArg::Value(v) => Ok(v),
            RawArg::NonInteger(n) => Ok(Arg::Number(n)),
            RawArg::Ident(s) => Err(self.err_at(
                i,
                format!("invalid {what}{suffix} argument value '{s}', must be string, number, boolean, agent property reference or null"),
            )),
        }
    }

    fn root_kind(&mut self) -> Result<NodeKind, ParseError> {
        let args = self.args()?;
        let name = match args.as_slice() {
            [] => None,
            [(RawArg::Ident(n), _)] => Some(n.clone()),
            [(_, i), ..] => return Err(self.err_at(*i, "expected single root name argument")),
        };
        Ok(NodeKind::Root { name })
    }

    /// Integer arguments of repeat, retry and wait: `[n]` or `[min, max]`.
    fn count(&mut self, what: &str, plural: &str) -> Result<Count, ParseError> {
        let at = self.pos;
        let args = self.args()?;
        let mut nums = Vec::new();
        for (a, i) in &args {
            match a {
                RawArg::Value(Arg::Number(n)) if n.abs() <= MAX_COUNT => nums.push(*n),
                RawArg::Value(Arg::Number(_)) => {
                    return Err(self.err_at(
                        *i,
                        format!("{what} {plural} larger than 2^53 are not supported"),
                    ))
                }
                _ => return Err(self.err_at(*i, format!("{what} {plural} must be integer values"))),
            }
        }
        let neg = |n: f64| n < 0.0;
        match nums.as_slice() {
            [] => Ok(Count::Unbounded),
            [n] => {
                if neg(*n) {
                    return Err(self.err_at(
                        at,
                        format!(
                            "a {what} must have a positive {} if defined",
                            singular(plural)
                        ),
                    ));
                }
                Ok(Count::Exactly(*n as u64))
            }
            [a, b] => {
                if neg(*a) || neg(*b) {
                    return Err(self.err_at(
                        at,
                        format!(
                            "a {what} must have a positive minimum and maximum {} if defined",
                            singular(plural)
                        ),
                    ));
                }
                if a > b {
                    return Err(self.err_at(
                        at,
                        format!(
                            "a {what} must not have a minimum {} that exceeds the maximum",
                            singular(plural)
                        ),
                    ));
                }
                Ok(Count::Range(*a as u64, *b as u64))
            }
            _ => Err(self.err_at(
                at,
                format!(
                    "invalid number of {what} {} arguments defined",
                    plural.trim_end_matches('s').replace("counts", "count")
                ),
            )),
        }
    }

    fn counted_kind(&mut self, keyword: &str) -> Result<NodeKind, ParseError> {
        Ok(if keyword == "repeat" {
            NodeKind::Repeat {
                iterations: self.count("repeat node", "iteration counts")?,
            }
        } else {
            NodeKind::Retry {
                attempts: self.count("retry node", "attempt counts")?,
            }
        })
    }

    fn lotto_kind(&mut self) -> Result<NodeKind, ParseError> {
        let args = self.args()?;
        let mut weights = Vec::new();
        for (a, i) in &args {
            match a {
                RawArg::Value(Arg::Number(n)) if *n >= 0.0 && *n <= MAX_COUNT => {
                    weights.push(*n as u64)
                }
                _ => {
                    return Err(self.err_at(
                        *i,
                        "lotto node weight arguments must be positive integer values",
                    ))
                }
            }
        }
        let weights = if weights.is_empty() {
            None
        } else {
            Some(weights)
        };
        Ok(NodeKind::Lotto { weights })
    }

    fn call_kind(&mut self, keyword: &str) -> Result<NodeKind, ParseError> {
        // Actions and conditions are most of a tree: their argument lists share one buffer.
        let mut args = std::mem::take(&mut self.arg_buf);
        args.clear();
        let kind = self.call_kind_with(keyword, &mut args);
        args.clear();
        self.arg_buf = args;
        kind
    }

    fn call_kind_with(
        &mut self,
        keyword: &str,
        args: &mut Vec<(RawArg, usize)>,
    ) -> Result<NodeKind, ParseError> {
        let at = self.pos;
        self.args_into(args)?;
        let mut it = args.drain(..);
        let name = match it.next() {
            Some((RawArg::Ident(n), _)) => n,
            Some((_, i)) => {
                return Err(self.err_at(i, format!("expected {keyword} name identifier argument")))
            }
            None => {
                return Err(self.err_at(at, format!("expected {keyword} name identifier argument")))
            }
        };
        let mut call_args = Vec::with_capacity(it.len());
        for (a, i) in it {
            call_args.push(self.value_arg(a, i, keyword, " node")?);
        }
        let call = Call::new(name, call_args);
        Ok(if keyword == "action" {
            NodeKind::Action(call)
        } else {
            NodeKind::Condition(call)
        })
    }

    fn wait_kind(&mut self) -> Result<NodeKind, ParseError> {
        let duration = self.count("wait node", "durations")?;
        Ok(NodeKind::Wait { duration })
    }

    fn branch_kind(&mut self) -> Result<NodeKind, ParseError> {
        let at = self.pos;
        let args = self.args()?;
        match args.as_slice() {
            [(RawArg::Ident(r), _)] => Ok(NodeKind::Branch {
                reference: r.clone(),
            }),
            [(_, i), ..] => Err(self.err_at(*i, "expected single branch name argument")),
            [] => Err(self.err_at(at, "expected single branch name argument")),
        }
    }

    /// One unnamed main root, unique names, and branch references from the main root that resolve
    /// without cycles (Mistreevous checks only what the main root reaches).
    fn check_roots(&self) -> Result<(), ParseError> {
        let roots = self.tree.roots();
        let mains: Vec<NodeId> = roots
            .iter()
            .copied()
            .filter(|&r| matches!(self.tree.node(r).kind, NodeKind::Root { name: None }))
            .collect();
        if mains.len() != 1 {
            let at = mains.get(1).copied();
            let msg = "expected single unnamed root node at base of definition to act as main root";
            return Err(match at {
                Some(id) => self.err_node(id, format!("{msg} (found {})", mains.len())),
                None => ParseError::new(1, 1, format!("{msg} (found none)")),
            });
        }
        let mut seen: HashSet<&str> = HashSet::new();
        for &r in roots {
            if let NodeKind::Root { name: Some(n) } = &self.tree.node(r).kind {
                if !seen.insert(n) {
                    return Err(self.err_node(
                        r,
                        format!("multiple root nodes found with duplicate name '{n}'"),
                    ));
                }
            }
        }
        if !self.has_branches {
            // Nothing to follow: skip walking the whole tree (and no branch makes it deeper than it reads).
            return Ok(());
        }
        self.follow_refs(mains[0])?;
        match too_deep(&self.tree) {
            Some(id) => Err(self.err_node(
                id,
                format!(
                    "the tree nests deeper than {MAX_DEPTH} levels through the subtrees this branch reaches"
                ),
            )),
            None => Ok(()),
        }
    }

    /// Follows the branch references from the main root, depth first, as Mistreevous does when it builds
    /// the tree, and reports the first reference to an undefined root or back into the current path.
    ///
    /// Iterative (a chain of references as long as the input does not recurse), and each root is followed
    /// once: a root whose references were all followed without an error reaches no cycle and no undefined
    /// root, so following it again (Mistreevous does, for every branch) finds nothing either.
    fn follow_refs(&self, main: NodeId) -> Result<(), ParseError> {
        let tree = &self.tree;
        let mut by_name: HashMap<&str, NodeId> = HashMap::new();
        for &r in tree.roots() {
            if let NodeKind::Root { name: Some(n) } = &tree.node(r).kind {
                by_name.entry(n.as_str()).or_insert(r);
            }
        }
        let branches = |root: NodeId| -> Vec<(NodeId, &str)> {
            tree.preorder(root)
                .into_iter()
                .filter_map(|id| match &tree.node(id).kind {
                    NodeKind::Branch { reference } => Some((id, reference.as_str())),
                    _ => None,
                })
                .collect()
        };
        let mut done: HashSet<NodeId> = HashSet::new();
        let mut on_path: HashSet<NodeId> = HashSet::from([main]);
        let mut stack = vec![(main, branches(main), 0usize)];
        while let Some((root, list, i)) = stack.last_mut() {
            let root = *root;
            let Some(&(id, reference)) = list.get(*i) else {
                done.insert(root);
                on_path.remove(&root);
                stack.pop();
                continue;
            };
            *i += 1;
            let Some(&target) = by_name.get(reference) else {
                let msg = match &tree.node(root).kind {
                    NodeKind::Root { name: Some(n) } => format!(
                        "subtree '{n}' has branch node that references root node '{reference}' which has not been defined"
                    ),
                    _ => format!(
                        "primary tree has branch node that references root node '{reference}' which has not been defined"
                    ),
                };
                return Err(self.err_node(id, msg));
            };
            if on_path.contains(&target) {
                let mut names: Vec<String> = stack
                    .iter()
                    .filter_map(|(r, _, _)| root_name(tree, *r))
                    .collect();
                names.push(reference.to_string());
                return Err(self.err_node(
                    id,
                    format!(
                        "circular dependency found in branch node references: {}",
                        names.join(" => ")
                    ),
                ));
            }
            if done.contains(&target) {
                continue;
            }
            on_path.insert(target);
            stack.push((target, branches(target), 0));
        }
        Ok(())
    }
}

fn root_name(tree: &Tree, id: NodeId) -> Option<String> {
    match &tree.node(id).kind {
        NodeKind::Root { name } => name.clone(),
        _ => None,
    }
}

/// The node keyword `w` names, ignoring ASCII case, as its lowercase spelling (`w` itself, unchanged,
/// when it names none: the caller reports it).
fn node_keyword(w: &str) -> &str {
    super::NODE_KEYWORDS
        .iter()
        .find(|k| k.eq_ignore_ascii_case(w))
        .copied()
        .unwrap_or(w)
}

/// The attribute keyword `w` names, ignoring ASCII case, as its lowercase spelling.
fn attribute_keyword(w: &str) -> Option<&'static str> {
    static KEYWORDS: [&str; 5] = ["while", "until", "entry", "exit", "step"];
    // No attribute keyword is shorter than 4 or longer than 5 characters: most words are ruled out at once.
    if !(4..=5).contains(&w.len()) {
        return None;
    }
    if let Some(k) = KEYWORDS.iter().find(|&&k| k == w) {
        return Some(k);
    }
    if !w.bytes().any(|b| b.is_ascii_uppercase()) {
        return None;
    }
    KEYWORDS.iter().find(|k| k.eq_ignore_ascii_case(w)).copied()
}

/// The number of characters in `s`.
fn count_chars(s: &str) -> u32 {
    if s.is_ascii() {
        s.len() as u32
    } else {
        s.chars().count() as u32
    }
}

fn singular(plural: &str) -> &str {
    match plural {
        "iteration counts" => "number of iterations",
        "attempt counts" => "number of attempts",
        _ => "duration",
    }
}

fn tok_text(t: &Token<'_>) -> String {
    t.text()
}

/// Mistreevous's `getArgumentDefinition`: what a token inside an argument list means.
fn raw_arg(t: &Token<'_>) -> RawArg {
    match &t.kind {
        TokKind::Str(s) => RawArg::Value(Arg::Str(s.to_string())),
        TokKind::Punct(c) => RawArg::Ident(c.to_string()),
        TokKind::Word(w) => {
            let w: &str = w;
            match w {
                "null" => return RawArg::Value(Arg::Null),
                "true" => return RawArg::Value(Arg::Bool(true)),
                "false" => return RawArg::Value(Arg::Bool(false)),
                _ => {}
            }
            if let Some(n) = js_number(w) {
                return if n.is_integer {
                    RawArg::Value(Arg::Number(n.value))
                } else {
                    RawArg::NonInteger(n.value)
                };
            }
            let b = w.as_bytes();
            if b.len() > 1 && b[0] == b'$' && (b[1] == b'_' || b[1].is_ascii_alphabetic()) {
                return RawArg::Value(Arg::PropRef(w[1..].to_string()));
            }
            RawArg::Ident(w.to_string())
        }
    }
}
