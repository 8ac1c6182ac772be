//! The expanded tree the executor runs: one instance per node, with `branch` references replaced in place.
//!
//! Mistreevous builds a node object per definition node and replaces every `branch [Name]` by a fresh copy
//! of the *child* of `root [Name]` (the named root node itself, with any attributes it carries, is not part
//! of the running tree). This module does the same and numbers the instances in depth-first pre-order, the
//! order of `BehaviourTree.getTreeNodeDetails()`: instance 0 is the main root.

use crate::tree::{Attributes, Family, NodeId, NodeKind, Span, Tree};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The identity of one node instance of the expanded tree: its position in depth-first pre-order.
///
/// A node outside named roots has exactly one instance; a node inside `root [Name]` has one instance per
/// `branch [Name]` that reaches it (none when no branch does).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct InstanceId(pub u32);

impl InstanceId {
    /// The instance's index in per-instance tables.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl fmt::Display for InstanceId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "@{}", self.0)
    }
}

/// One node instance: which tree node it runs and where it sits in the expanded tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// The tree node this instance was made from.
    pub node: NodeId,
    /// The branch nodes this instance stands in for, outermost first: empty for ordinary nodes; for the
    /// child of `root [Name]` reached through `branch [Name]`, that branch node (several when a named root's
    /// child is itself a branch).
    pub branches: Vec<NodeId>,
    /// The parent instance (`None` for the main root).
    pub parent: Option<InstanceId>,
    /// The child instances in order.
    pub children: Vec<InstanceId>,
    /// The node's kind (never [`NodeKind::Branch`]: branches are replaced by what they reference).
    pub kind: NodeKind,
    /// The node's guards and callbacks.
    pub attrs: Attributes,
}

/// Why a tree cannot be run: the definition checks Mistreevous makes when it builds a tree.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BuildError {
    /// The node at fault, when there is one.
    pub node: Option<NodeId>,
    /// Where that node was written, when it came from text.
    pub span: Option<Span>,
    /// What is wrong.
    pub message: String,
}

impl BuildError {
    fn at(tree: &Tree, node: Option<NodeId>, message: impl Into<String>) -> Self {
        BuildError {
            node,
            span: node.and_then(|n| tree.get(n)).and_then(|n| n.span),
            message: message.into(),
        }
    }
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.span {
            Some(s) => write!(f, "{}:{}: {}", s.line, s.col, self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for BuildError {}

/// Expanded trees larger than this are refused (branch references can multiply a tree exponentially).
pub const MAX_INSTANCES: usize = 1_000_000;

/// Checks the definition and expands it into instances in pre-order.
pub(crate) fn expand(tree: &Tree) -> Result<Vec<Instance>, BuildError> {
    let main = check_roots(tree)?;
    for &r in tree.roots() {
        for n in tree.preorder(r) {
            check_node(tree, n)?;
        }
    }
    check_references(tree, main)?;
    let mut out = Vec::new();
    push_instance(tree, main, None, Vec::new(), &mut out)?;
    Ok(out)
}

fn check_roots(tree: &Tree) -> Result<NodeId, BuildError> {
    let mut main = None;
    let mut names: Vec<&str> = Vec::new();
    for &r in tree.roots() {
        match &tree.node(r).kind {
            NodeKind::Root { name: None } => {
                if main.is_some() {
                    return Err(BuildError::at(
                        tree,
                        Some(r),
                        "expected single unnamed root node at base of definition to act as main root",
                    ));
                }
                main = Some(r);
            }
            NodeKind::Root { name: Some(n) } => {
                if names.contains(&n.as_str()) {
                    return Err(BuildError::at(
                        tree,
                        Some(r),
                        format!("multiple root nodes found with duplicate name '{n}'"),
                    ));
                }
                names.push(n);
            }
            other => {
                return Err(BuildError::at(
                    tree,
                    Some(r),
                    format!(
                        "expected root node at base of definition but got node of type '{}'",
                        other.keyword()
                    ),
                ))
            }
        }
    }
    main.ok_or_else(|| {
        BuildError::at(
            tree,
            None,
            "expected single unnamed root node at base of definition to act as main root",
        )
    })
}

fn check_node(tree: &Tree, id: NodeId) -> Result<(), BuildError> {
    let node = tree.node(id);
    let kw = node.kind.keyword();
    let n = node.children.len();
    if node.parent.is_some() && matches!(node.kind, NodeKind::Root { .. }) {
        return Err(BuildError::at(
            tree,
            Some(id),
            "a root node cannot be the child of another node",
        ));
    }
    match node.kind.family() {
        Family::Decorator if n != 1 => {
            return Err(BuildError::at(
                tree,
                Some(id),
                format!("a {kw} node must have a single child node defined"),
            ))
        }
        Family::Composite if n == 0 => {
            return Err(BuildError::at(
                tree,
                Some(id),
                format!("a {kw} node must have at least a single child node defined"),
            ))
        }
        Family::Leaf if n != 0 => {
            return Err(BuildError::at(
                tree,
                Some(id),
                format!("a {kw} node cannot have child nodes"),
            ))
        }
        _ => {}
    }
    match &node.kind {
        NodeKind::Lotto { weights: Some(w) } if w.len() != n => Err(BuildError::at(
            tree,
            Some(id),
            "expected a number of weight arguments matching the number of child nodes for lotto node",
        )),
        NodeKind::Repeat {
            iterations: crate::tree::Count::Range(a, b),
        }
        | NodeKind::Retry {
            attempts: crate::tree::Count::Range(a, b),
        }
        | NodeKind::Wait {
            duration: crate::tree::Count::Range(a, b),
        } if a > b => Err(BuildError::at(
            tree,
            Some(id),
            format!("a {kw} node must not have a minimum that exceeds its maximum"),
        )),
        NodeKind::Branch { .. } if !node.attrs.is_empty() => Err(BuildError::at(
            tree,
            Some(id),
            "guards and callbacks should not be defined for branch nodes",
        )),
        _ => Ok(()),
    }
}

/// Mistreevous's `validateBranchSubtreeLinks`: follows references from the main root, depth first in
/// pre-order, reporting the first circular path or missing root. Named roots no branch reaches are not
/// followed (Mistreevous accepts dangling or circular references there).
fn check_references(tree: &Tree, main: NodeId) -> Result<(), BuildError> {
    let mut path: Vec<Option<String>> = Vec::new();
    let mut budget = MAX_INSTANCES;
    follow(tree, main, &mut path, &mut budget)
}

fn follow(
    tree: &Tree,
    root: NodeId,
    path: &mut Vec<Option<String>>,
    budget: &mut usize,
) -> Result<(), BuildError> {
    let name = match &tree.node(root).kind {
        NodeKind::Root { name } => name.clone(),
        _ => None,
    };
    if path.contains(&name) {
        let mut bad: Vec<&str> = path.iter().flatten().map(String::as_str).collect();
        bad.extend(name.as_deref());
        return Err(BuildError::at(
            tree,
            Some(root),
            format!(
                "circular dependency found in branch node references: {}",
                bad.join(" => ")
            ),
        ));
    }
    for n in tree.preorder(root) {
        let NodeKind::Branch { reference } = &tree.node(n).kind else {
            continue;
        };
        if *budget == 0 {
            return Err(BuildError::at(
                tree,
                Some(n),
                "branch references expand to too many nodes",
            ));
        }
        *budget -= 1;
        match tree.named_root(reference) {
            Some(target) => {
                path.push(name.clone());
                let r = follow(tree, target, path, budget);
                path.pop();
                r?;
            }
            None => {
                let msg = match &name {
                    Some(s) => format!(
                        "subtree '{s}' has branch node that references root node '{reference}' which has not been defined"
                    ),
                    None => format!(
                        "primary tree has branch node that references root node '{reference}' which has not been defined"
                    ),
                };
                return Err(BuildError::at(tree, Some(n), msg));
            }
        }
    }
    Ok(())
}

fn push_instance(
    tree: &Tree,
    id: NodeId,
    parent: Option<InstanceId>,
    mut branches: Vec<NodeId>,
    out: &mut Vec<Instance>,
) -> Result<InstanceId, BuildError> {
    let node = tree.node(id);
    if let NodeKind::Branch { reference } = &node.kind {
        // Checked by `check_references`: the root exists and has exactly one child.
        let target = tree
            .named_root(reference)
            .ok_or_else(|| BuildError::at(tree, Some(id), "branch to a missing root"))?;
        let child = tree.children(target)[0];
        branches.push(id);
        return push_instance(tree, child, parent, branches, out);
    }
    if out.len() >= MAX_INSTANCES {
        return Err(BuildError::at(
            tree,
            Some(id),
            "branch references expand to too many nodes",
        ));
    }
    let me = InstanceId(out.len() as u32);
    out.push(Instance {
        node: id,
        branches,
        parent,
        children: Vec::new(),
        kind: node.kind.clone(),
        attrs: node.attrs.clone(),
    });
    for &c in &node.children {
        let ci = push_instance(tree, c, Some(me), Vec::new(), out)?;
        out[me.index()].children.push(ci);
    }
    Ok(me)
}
