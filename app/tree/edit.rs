//! Undoable editing operations on a [`Tree`], for the graph and text editors.
//!
//! Each operation checks the tree's shape rules first (decorators take one child, leaves none, roots stay at
//! the top, a node never moves into its own subtree) and leaves the tree untouched when it refuses. Undo keeps
//! whole snapshots: trees are small and a snapshot restores ids and order exactly.

use super::{match_trees, Attributes, Family, Matching, Node, NodeId, NodeKind, Tree};
use std::collections::HashMap;
use std::fmt;

/// Why an edit was refused; the tree is unchanged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EditError(pub String);

impl fmt::Display for EditError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for EditError {}

fn err<T>(msg: impl Into<String>) -> Result<T, EditError> {
    Err(EditError(msg.into()))
}

/// A tree with an undo/redo history of labelled edits.
#[derive(Debug, Clone, Default)]
pub struct Editor {
    tree: Tree,
    undo: Vec<(String, Tree)>,
    redo: Vec<(String, Tree)>,
    /// Most snapshots kept for undo.
    pub limit: usize,
    /// The next id no tree of this editor has used, for nodes a replacement adds.
    next_fresh: usize,
}

impl Editor {
    /// An editor over `tree` with an empty history.
    pub fn new(tree: Tree) -> Self {
        Editor {
            tree,
            undo: Vec::new(),
            redo: Vec::new(),
            limit: 500,
            next_fresh: 0,
        }
    }

    /// The current tree.
    pub fn tree(&self) -> &Tree {
        &self.tree
    }

    /// Replaces the whole tree (for example after a text edit parsed), as one undoable step.
    ///
    /// The new tree's nodes take the ids of the current nodes they match (see [`match_trees`]), and the
    /// others get ids never used in this editor, so anything keyed by id (breakpoints, the selection) stays on
    /// its node. Returns the matching, old tree to the given tree's original ids.
    pub fn replace(&mut self, label: &str, tree: Tree) -> Matching {
        let m = match_trees(&self.tree, &tree);
        let mut next = self.tree.id_bound().max(self.next_fresh);
        let mut ids = HashMap::new();
        for id in tree.all_preorder().into_iter().chain(tree.ids()) {
            if ids.contains_key(&id) {
                continue;
            }
            let to = m.old_of(id).unwrap_or_else(|| {
                next += 1;
                NodeId(next as u32 - 1)
            });
            ids.insert(id, to);
        }
        self.next_fresh = next;
        let mut tree = tree.renumbered(&ids);
        tree.reserve_ids(next);
        self.checkpoint(label);
        self.tree = tree;
        m
    }

    /// Copies source positions from `from` (the same tree re-parsed from text) onto the current tree, node
    /// by node in pre-order, without touching ids or history. Does nothing unless the structures match.
    pub fn refresh_spans(&mut self, from: &Tree) {
        if !from.same_structure(&self.tree) {
            return;
        }
        let ours = self.tree.all_preorder();
        let theirs = from.all_preorder();
        for (a, b) in ours.iter().zip(&theirs) {
            let span = from.get(*b).and_then(|n| n.span);
            if let Some(n) = self.tree.get_mut(*a) {
                n.span = span;
            }
        }
    }

    /// Whether there is something to undo.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether there is something to redo.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// The label of the edit [`Editor::undo`] would revert.
    pub fn undo_label(&self) -> Option<&str> {
        self.undo.last().map(|(l, _)| l.as_str())
    }

    /// Reverts the last edit; returns false when there is none.
    pub fn undo(&mut self) -> bool {
        match self.undo.pop() {
            Some((label, prev)) => {
                let cur = std::mem::replace(&mut self.tree, prev);
                self.redo.push((label, cur));
                true
            }
            None => false,
        }
    }

    /// Re-applies the last undone edit; returns false when there is none.
    pub fn redo(&mut self) -> bool {
        match self.redo.pop() {
            Some((label, next)) => {
                let cur = std::mem::replace(&mut self.tree, next);
                self.undo.push((label, cur));
                true
            }
            None => false,
        }
    }

    fn checkpoint(&mut self, label: &str) {
        self.undo.push((label.to_string(), self.tree.clone()));
        if self.undo.len() > self.limit {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// Runs `f` on a copy of the tree and commits it as one undoable step only if it succeeds.
    fn apply<T>(
        &mut self,
        label: &str,
        f: impl FnOnce(&mut Tree) -> Result<T, EditError>,
    ) -> Result<T, EditError> {
        let mut work = self.tree.clone();
        let out = f(&mut work)?;
        self.checkpoint(label);
        self.tree = work;
        Ok(out)
    }

    /// Inserts a new leaf or empty-bodied node under `parent` at `index`; returns its id.
    ///
    /// A composite or decorator inserted this way has no children yet, which the formats reject until one is
    /// added; the UI inserts leaves or wraps instead.
    pub fn insert(
        &mut self,
        parent: NodeId,
        index: usize,
        kind: NodeKind,
    ) -> Result<NodeId, EditError> {
        self.apply("insert node", |t| {
            if matches!(kind, NodeKind::Root { .. }) {
                return err("a root node cannot be the child of another node");
            }
            check_can_take_child(t, parent)?;
            let id = t.alloc(Node::new(kind));
            t.attach_at(parent, id, index);
            Ok(id)
        })
    }

    /// Inserts a copy of a subtree taken from another tree under `parent` at `index`; returns its id.
    pub fn insert_subtree(
        &mut self,
        parent: NodeId,
        index: usize,
        src: &Tree,
        src_id: NodeId,
    ) -> Result<NodeId, EditError> {
        self.apply("paste subtree", |t| {
            if src.get(src_id).is_none() {
                return err("nothing to paste");
            }
            if matches!(src.node(src_id).kind, NodeKind::Root { .. }) {
                return err("a root node cannot be the child of another node");
            }
            check_can_take_child(t, parent)?;
            let id = t.graft(src, src_id);
            t.attach_at(parent, id, index);
            Ok(id)
        })
    }

    /// Deletes a node and its subtree. The main root cannot be deleted; a named root can.
    pub fn delete(&mut self, id: NodeId) -> Result<(), EditError> {
        self.apply("delete node", |t| {
            let n = t.get(id).ok_or_else(|| EditError("no such node".into()))?;
            if matches!(n.kind, NodeKind::Root { name: None }) {
                return err("the main root cannot be deleted");
            }
            t.remove_subtree(id);
            Ok(())
        })
    }

    /// Moves a node (with its subtree) under `new_parent` at `index` among its children.
    ///
    /// `index` counts the new parent's children before the move, so moving a node one place right among its
    /// siblings uses its current index + 2, as in most list-reorder APIs.
    pub fn move_node(
        &mut self,
        id: NodeId,
        new_parent: NodeId,
        index: usize,
    ) -> Result<(), EditError> {
        self.apply("move node", |t| {
            let n = t.get(id).ok_or_else(|| EditError("no such node".into()))?;
            if matches!(n.kind, NodeKind::Root { .. }) {
                return err("a root node cannot be moved under another node");
            }
            if t.is_ancestor_or_self(id, new_parent) {
                return err("a node cannot be moved into its own subtree");
            }
            let old_parent = n.parent;
            let mut index = index;
            if old_parent == Some(new_parent) {
                let cur = t
                    .children(new_parent)
                    .iter()
                    .position(|&c| c == id)
                    .unwrap_or(0);
                if index > cur {
                    index -= 1;
                }
            } else {
                check_can_take_child(t, new_parent)?;
            }
            t.detach(id);
            t.attach_at(new_parent, id, index);
            Ok(())
        })
    }

    /// Wraps a node in a new decorator of kind `kind` placed where the node was; returns the decorator's id.
    pub fn wrap(&mut self, id: NodeId, kind: NodeKind) -> Result<NodeId, EditError> {
        self.apply("wrap node", |t| {
            if kind.family() == Family::Leaf {
                return err("only a decorator or composite can wrap a node");
            }
            if matches!(kind, NodeKind::Root { .. }) {
                return err("a root node cannot be the child of another node");
            }
            let n = t.get(id).ok_or_else(|| EditError("no such node".into()))?;
            if matches!(n.kind, NodeKind::Root { .. }) {
                return err("a root node cannot be wrapped");
            }
            let (parent, index) = t
                .detach(id)
                .ok_or_else(|| EditError("node is not attached".into()))?;
            let parent = parent.ok_or_else(|| EditError("node has no parent".into()))?;
            let w = t.alloc(Node::new(kind));
            t.attach_at(parent, w, index);
            t.attach(w, id);
            Ok(w)
        })
    }

    /// Removes a decorator (or a composite with exactly one child), putting its child in its place.
    pub fn unwrap(&mut self, id: NodeId) -> Result<NodeId, EditError> {
        self.apply("unwrap node", |t| {
            let n = t.get(id).ok_or_else(|| EditError("no such node".into()))?;
            if matches!(n.kind, NodeKind::Root { .. }) {
                return err("a root node cannot be unwrapped");
            }
            if n.children.len() != 1 {
                return err(format!(
                    "only a node with exactly one child can be unwrapped; '{}' has {}",
                    n.kind.keyword(),
                    n.children.len()
                ));
            }
            let child = n.children[0];
            let (parent, index) = t
                .detach(id)
                .ok_or_else(|| EditError("node is not attached".into()))?;
            t.detach(child);
            if let Some(p) = parent {
                t.attach_at(p, child, index);
            }
            t.remove_subtree(id);
            Ok(child)
        })
    }

    /// Changes a node's kind, keeping its children and attributes, when the new kind can hold them.
    pub fn change_kind(&mut self, id: NodeId, kind: NodeKind) -> Result<(), EditError> {
        self.apply("change kind", |t| {
            let n = t.get(id).ok_or_else(|| EditError("no such node".into()))?;
            let is_root = matches!(n.kind, NodeKind::Root { .. });
            if is_root != matches!(kind, NodeKind::Root { .. }) {
                return err("only a root can be a root; change the root's name instead");
            }
            // A definition has exactly one unnamed main root, and its named roots have distinct names.
            match (&n.kind, &kind) {
                (NodeKind::Root { name: None }, NodeKind::Root { name: Some(_) }) => {
                    return err("the main root has no name; name another root instead")
                }
                (NodeKind::Root { name: Some(_) }, NodeKind::Root { name: None }) => {
                    return err("there is already a main root (the unnamed one)")
                }
                (NodeKind::Root { name: Some(old) }, NodeKind::Root { name: Some(new) })
                    if old != new && t.named_root(new).is_some() =>
                {
                    return err(format!("there is already a root named '{new}'"))
                }
                _ => {}
            }
            let count = n.children.len();
            match kind.family() {
                Family::Leaf if count > 0 => {
                    return err(format!(
                        "'{}' is a leaf and cannot keep {count} children",
                        kind.keyword()
                    ))
                }
                Family::Decorator if count > 1 => {
                    return err(format!(
                        "'{}' is a decorator and takes a single child, not {count}",
                        kind.keyword()
                    ))
                }
                _ => {}
            }
            if let NodeKind::Branch { .. } = kind {
                if !n.attrs.is_empty() {
                    return err("a branch node cannot carry guards or callbacks");
                }
            }
            t.get_mut(id).expect("checked").kind = kind;
            Ok(())
        })
    }

    /// Replaces the arguments of an action or condition leaf (its name is `name`).
    pub fn edit_call(
        &mut self,
        id: NodeId,
        name: &str,
        args: Vec<super::Arg>,
    ) -> Result<(), EditError> {
        self.apply("edit arguments", |t| {
            let n = t
                .get_mut(id)
                .ok_or_else(|| EditError("no such node".into()))?;
            match &mut n.kind {
                NodeKind::Action(c) | NodeKind::Condition(c) => {
                    if name.is_empty() {
                        return err("an action or condition needs a name");
                    }
                    c.name = name.to_string();
                    c.args = args;
                    Ok(())
                }
                other => err(format!("'{}' has no call arguments", other.keyword())),
            }
        })
    }

    /// Replaces a node's guards and callbacks.
    pub fn set_attributes(&mut self, id: NodeId, attrs: Attributes) -> Result<(), EditError> {
        self.apply("edit attributes", |t| {
            let n = t
                .get_mut(id)
                .ok_or_else(|| EditError("no such node".into()))?;
            if matches!(n.kind, NodeKind::Branch { .. }) && !attrs.is_empty() {
                return err("a branch node cannot carry guards or callbacks");
            }
            n.attrs = attrs;
            Ok(())
        })
    }
}

fn check_can_take_child(t: &Tree, parent: NodeId) -> Result<(), EditError> {
    let p = t
        .get(parent)
        .ok_or_else(|| EditError("no such parent node".into()))?;
    match p.kind.family() {
        Family::Leaf => err(format!(
            "'{}' is a leaf and cannot have children",
            p.kind.label()
        )),
        Family::Decorator if !p.children.is_empty() => err(format!(
            "a decorator node must only have a single child node; '{}' already has one",
            p.kind.label()
        )),
        _ => Ok(()),
    }
}
