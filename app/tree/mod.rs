//! The behavior-tree model: an arena of nodes with stable ids, ordered children and several roots.
//!
//! Every format (MDSL, Mistreevous JSON, BehaviorTree.CPP XML) reads into and writes from this model;
//! the executor, verifier and editors work on it. It knows nothing of any UI.

mod edit;
pub mod matching;
mod node;

pub use edit::{EditError, Editor};
pub use matching::{match_trees, Matching};
pub use node::{format_number, Arg, Attributes, Call, Count, Family, Guard, NodeKind};

use std::fmt;

/// A stable node identity: never reused within a tree, kept across edits and undo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(pub u32);

impl fmt::Display for NodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "#{}", self.0)
    }
}

/// Where a node was written in a source text, for error messages and editor underlines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Span {
    /// 1-based line of the node's keyword.
    pub line: u32,
    /// 1-based column (in characters) of the node's keyword.
    pub col: u32,
    /// Byte offset where the node starts.
    pub start: usize,
    /// Byte offset just past the node's last character (closing brace or bracket).
    pub end: usize,
}

/// One node in the arena.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// What the node is.
    pub kind: NodeKind,
    /// Guards and callbacks.
    pub attrs: Attributes,
    /// Children in order.
    pub children: Vec<NodeId>,
    /// The parent; `None` for roots.
    pub parent: Option<NodeId>,
    /// Source position when the node was parsed from text.
    pub span: Option<Span>,
}

impl Node {
    /// A node of the given kind with no attributes, children or position.
    pub fn new(kind: NodeKind) -> Self {
        Node {
            kind,
            attrs: Attributes::default(),
            children: Vec::new(),
            parent: None,
            span: None,
        }
    }
}

/// A whole definition: one unnamed main root and any number of named roots, in source order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Tree {
    nodes: Vec<Option<Node>>,
    roots: Vec<NodeId>,
}

impl Tree {
    /// An empty definition (no roots). Formats produce trees with at least one root.
    pub fn new() -> Self {
        Tree::default()
    }

    /// Adds a detached node and returns its id. Use [`Tree::attach`] or [`Tree::add_root`] to place it.
    pub fn alloc(&mut self, node: Node) -> NodeId {
        let id = NodeId(self.nodes.len() as u32);
        self.nodes.push(Some(node));
        id
    }

    /// Adds a root node (its kind should be [`NodeKind::Root`]) at the end of the root list.
    pub fn add_root(&mut self, id: NodeId) {
        if let Some(n) = self.get_mut(id) {
            n.parent = None;
        }
        self.roots.push(id);
    }

    /// Appends `child` to `parent`'s children and sets its parent link.
    pub fn attach(&mut self, parent: NodeId, child: NodeId) {
        self.attach_at(parent, child, usize::MAX);
    }

    /// Inserts `child` among `parent`'s children at `index` (clamped to the end).
    pub fn attach_at(&mut self, parent: NodeId, child: NodeId, index: usize) {
        if let Some(c) = self.get_mut(child) {
            c.parent = Some(parent);
        }
        if let Some(p) = self.get_mut(parent) {
            let i = index.min(p.children.len());
            p.children.insert(i, child);
        }
    }

    /// The node with this id, if it exists.
    pub fn get(&self, id: NodeId) -> Option<&Node> {
        self.nodes.get(id.0 as usize).and_then(|n| n.as_ref())
    }

    /// The node with this id, mutably.
    pub fn get_mut(&mut self, id: NodeId) -> Option<&mut Node> {
        self.nodes.get_mut(id.0 as usize).and_then(|n| n.as_mut())
    }

    /// The node with this id. Panics on a stale id; use [`Tree::get`] where ids come from outside.
    pub fn node(&self, id: NodeId) -> &Node {
        self.get(id).expect("stale node id")
    }

    /// The root nodes in source order (the main root among them).
    pub fn roots(&self) -> &[NodeId] {
        &self.roots
    }

    /// The named roots by name (the first of a duplicated name wins, as Mistreevous resolves a branch),
    /// for following `branch [name]` references in time linear in the tree.
    pub fn roots_by_name(&self) -> std::collections::HashMap<&str, NodeId> {
        let mut roots = std::collections::HashMap::new();
        for &r in &self.roots {
            if let NodeKind::Root { name: Some(n) } = &self.node(r).kind {
                roots.entry(n.as_str()).or_insert(r);
            }
        }
        roots
    }

    /// The unnamed main root, if any.
    pub fn main_root(&self) -> Option<NodeId> {
        self.roots
            .iter()
            .copied()
            .find(|&r| matches!(self.node(r).kind, NodeKind::Root { name: None }))
    }

    /// The root named `name`.
    pub fn named_root(&self, name: &str) -> Option<NodeId> {
        self.roots
            .iter()
            .copied()
            .find(|&r| matches!(&self.node(r).kind, NodeKind::Root { name: Some(n) } if n == name))
    }

    /// The children of a node in order (empty for a stale id).
    pub fn children(&self, id: NodeId) -> &[NodeId] {
        self.get(id).map(|n| n.children.as_slice()).unwrap_or(&[])
    }

    /// The parent of a node.
    pub fn parent(&self, id: NodeId) -> Option<NodeId> {
        self.get(id).and_then(|n| n.parent)
    }

    /// Number of live nodes.
    pub fn len(&self) -> usize {
        self.nodes.iter().filter(|n| n.is_some()).count()
    }

    /// Whether the tree has no nodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// One past the largest id ever allocated: a bound for per-node tables indexed by id.
    pub fn id_bound(&self) -> usize {
        self.nodes.len()
    }

    /// All live node ids in arena order.
    pub fn ids(&self) -> impl Iterator<Item = NodeId> + '_ {
        self.nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| n.is_some())
            .map(|(i, _)| NodeId(i as u32))
    }

    /// The nodes below `id` (including it) in depth-first pre-order.
    pub fn preorder(&self, id: NodeId) -> Vec<NodeId> {
        let mut out = Vec::new();
        let mut stack = vec![id];
        while let Some(n) = stack.pop() {
            if self.get(n).is_none() {
                continue;
            }
            out.push(n);
            for &c in self.children(n).iter().rev() {
                stack.push(c);
            }
        }
        out
    }

    /// All nodes of all roots in depth-first pre-order, roots in source order.
    pub fn all_preorder(&self) -> Vec<NodeId> {
        self.roots.iter().flat_map(|&r| self.preorder(r)).collect()
    }

    /// The ancestors of `id`, nearest first, up to its root.
    pub fn ancestors(&self, id: NodeId) -> Vec<NodeId> {
        let mut out = Vec::new();
        let mut cur = self.parent(id);
        while let Some(p) = cur {
            out.push(p);
            cur = self.parent(p);
        }
        out
    }

    /// Whether `a` is `b` or one of its ancestors.
    pub fn is_ancestor_or_self(&self, a: NodeId, b: NodeId) -> bool {
        a == b || self.ancestors(b).contains(&a)
    }

    /// Removes a subtree from the arena (and from its parent or the root list). Ids are not reused.
    pub(crate) fn remove_subtree(&mut self, id: NodeId) {
        self.detach(id);
        for n in self.preorder(id) {
            self.nodes[n.0 as usize] = None;
        }
    }

    /// Takes a node out of its parent's child list (or the root list) without deleting it.
    pub(crate) fn detach(&mut self, id: NodeId) -> Option<(Option<NodeId>, usize)> {
        let parent = self.parent(id);
        match parent {
            Some(p) => {
                let pn = self.get_mut(p)?;
                let i = pn.children.iter().position(|&c| c == id)?;
                pn.children.remove(i);
                if let Some(n) = self.get_mut(id) {
                    n.parent = None;
                }
                Some((Some(p), i))
            }
            None => {
                let i = self.roots.iter().position(|&r| r == id)?;
                self.roots.remove(i);
                Some((None, i))
            }
        }
    }

    /// Whether two trees have the same structure and values, ignoring ids and source positions.
    pub fn same_structure(&self, other: &Tree) -> bool {
        self.roots.len() == other.roots.len()
            && self
                .roots
                .iter()
                .zip(&other.roots)
                .all(|(&a, &b)| self.subtree_eq(a, other, b))
    }

    /// Whether the subtree at `a` equals `other`'s subtree at `b`, ignoring ids and positions.
    pub fn subtree_eq(&self, a: NodeId, other: &Tree, b: NodeId) -> bool {
        let (Some(na), Some(nb)) = (self.get(a), other.get(b)) else {
            return false;
        };
        na.kind.same_value(&nb.kind)
            && na.attrs.same_value(&nb.attrs)
            && na.children.len() == nb.children.len()
            && na
                .children
                .iter()
                .zip(&nb.children)
                .all(|(&ca, &cb)| self.subtree_eq(ca, other, cb))
    }

    /// The same tree with every live node's id replaced by `ids[old id]` (ids must be distinct; a live node
    /// missing from `ids` is dropped with its links). Used to give a replacing tree the ids of the nodes it
    /// matches, so that breakpoints and the selection follow their nodes.
    pub fn renumbered(&self, ids: &std::collections::HashMap<NodeId, NodeId>) -> Tree {
        let bound = ids.values().map(|id| id.0 as usize + 1).max().unwrap_or(0);
        let mut nodes: Vec<Option<Node>> = vec![None; bound];
        let map = |id: &NodeId| ids.get(id).copied();
        for id in self.ids() {
            let Some(to) = map(&id) else { continue };
            let mut n = self.node(id).clone();
            n.children = n.children.iter().filter_map(map).collect();
            n.parent = n.parent.as_ref().and_then(map);
            nodes[to.0 as usize] = Some(n);
        }
        Tree {
            nodes,
            roots: self.roots.iter().filter_map(map).collect(),
        }
    }

    /// Makes sure ids below `bound` are never handed out by [`Tree::alloc`] (they may belong to nodes of an
    /// earlier version that breakpoints still name).
    pub(crate) fn reserve_ids(&mut self, bound: usize) {
        if self.nodes.len() < bound {
            self.nodes.resize(bound, None);
        }
    }

    /// Copies the subtree at `id` of `src` into this arena (fresh ids), detached; returns the new id.
    pub fn graft(&mut self, src: &Tree, id: NodeId) -> NodeId {
        let n = src.node(id);
        let mut copy = n.clone();
        copy.children.clear();
        copy.parent = None;
        let new = self.alloc(copy);
        for &c in &n.children {
            let nc = self.graft(src, c);
            self.attach(new, nc);
        }
        new
    }
}
