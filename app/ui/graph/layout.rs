//! The tidy top-down tree layout and the structural signature that says when to redo it.
//!
//! Pure functions of a [`Tree`] and the node sizes: no egui context needed, so they can be tested alone.

use crate::tree::{NodeId, Tree};
use egui::{Pos2, Rect, Vec2};
use std::collections::hash_map::DefaultHasher;
use std::collections::HashMap;
use std::hash::{Hash, Hasher};

/// Horizontal space between neighbouring subtrees, in canvas units (points at zoom 1).
pub const H_GAP: f32 = 18.0;
/// Vertical space between rows.
pub const V_GAP: f32 = 44.0;
/// Horizontal space between two roots' trees.
pub const ROOT_GAP: f32 = 56.0;

/// The roots in drawing order: the main root first, then the named roots in source order.
pub fn ordered_roots(tree: &Tree) -> Vec<NodeId> {
    let mut roots: Vec<NodeId> = tree.roots().to_vec();
    if let Some(main) = tree.main_root() {
        roots.retain(|&r| r != main);
        roots.insert(0, main);
    }
    roots
}

/// Lays the tree out top-down in child order and returns every node's rectangle in canvas coordinates.
///
/// Each subtree gets the width of its children's subtrees side by side (or its own width if wider), a
/// parent is centred over its first and last child, every depth is one row as tall as its tallest node,
/// and the roots stand side by side, main root first, starting at the origin.
pub fn tidy_layout(tree: &Tree, size: impl Fn(NodeId) -> Vec2) -> HashMap<NodeId, Rect> {
    let roots = ordered_roots(tree);
    let mut sizes: HashMap<NodeId, Vec2> = HashMap::new();
    let mut depth: HashMap<NodeId, usize> = HashMap::new();
    let mut row_h: Vec<f32> = Vec::new();
    for &r in &roots {
        let mut stack = vec![(r, 0usize)];
        while let Some((n, d)) = stack.pop() {
            if tree.get(n).is_none() {
                continue;
            }
            let s = size(n);
            sizes.insert(n, s);
            depth.insert(n, d);
            if row_h.len() <= d {
                row_h.resize(d + 1, 0.0);
            }
            row_h[d] = row_h[d].max(s.y);
            for &c in tree.children(n) {
                stack.push((c, d + 1));
            }
        }
    }
    let mut row_top = Vec::with_capacity(row_h.len());
    let mut y = 0.0;
    for h in &row_h {
        row_top.push(y);
        y += h + V_GAP;
    }

    let mut widths: HashMap<NodeId, f32> = HashMap::new();
    for &r in &roots {
        measure(tree, r, &sizes, &mut widths);
    }

    let mut out = HashMap::new();
    let mut left = 0.0;
    for &r in &roots {
        if tree.get(r).is_none() {
            continue;
        }
        let placer = Placer {
            tree,
            sizes: &sizes,
            widths: &widths,
            depth: &depth,
            row_top: &row_top,
            row_h: &row_h,
        };
        placer.place(r, left, &mut out);
        left += widths[&r] + ROOT_GAP;
    }
    out
}

/// The width of the children of `id` placed side by side with gaps.
fn children_width(tree: &Tree, id: NodeId, widths: &HashMap<NodeId, f32>) -> f32 {
    let kids: Vec<f32> = tree
        .children(id)
        .iter()
        .filter_map(|c| widths.get(c).copied())
        .collect();
    if kids.is_empty() {
        0.0
    } else {
        kids.iter().sum::<f32>() + H_GAP * (kids.len() - 1) as f32
    }
}

/// Post-order: the width of each subtree.
fn measure(
    tree: &Tree,
    id: NodeId,
    sizes: &HashMap<NodeId, Vec2>,
    widths: &mut HashMap<NodeId, f32>,
) -> f32 {
    let Some(own) = sizes.get(&id).map(|s| s.x) else {
        return 0.0;
    };
    for &c in tree.children(id) {
        measure(tree, c, sizes, widths);
    }
    let w = own.max(children_width(tree, id, widths));
    widths.insert(id, w);
    w
}

struct Placer<'a> {
    tree: &'a Tree,
    sizes: &'a HashMap<NodeId, Vec2>,
    widths: &'a HashMap<NodeId, f32>,
    depth: &'a HashMap<NodeId, usize>,
    row_top: &'a [f32],
    row_h: &'a [f32],
}

impl Placer<'_> {
    /// Places the subtree of `id` in the band starting at `left`; returns the node's centre x.
    fn place(&self, id: NodeId, left: f32, out: &mut HashMap<NodeId, Rect>) -> f32 {
        let size = self.sizes[&id];
        let width = self.widths[&id];
        let block = children_width(self.tree, id, self.widths);
        let mut child_left = left + (width - block) / 2.0;
        let mut centres = Vec::new();
        for &c in self.tree.children(id) {
            let Some(&cw) = self.widths.get(&c) else {
                continue;
            };
            centres.push(self.place(c, child_left, out));
            child_left += cw + H_GAP;
        }
        let cx = match (centres.first(), centres.last()) {
            (Some(a), Some(b)) => {
                ((a + b) / 2.0).clamp(left + size.x / 2.0, left + width - size.x / 2.0)
            }
            _ => left + width / 2.0,
        };
        let d = self.depth[&id];
        let cy = self.row_top[d] + self.row_h[d] / 2.0;
        out.insert(id, Rect::from_center_size(Pos2::new(cx, cy), size));
        cx
    }
}

/// A cheap hash of everything that changes the layout: roots, parent/child order and each node's kind
/// and attributes (which decide its text and so its size).
pub fn signature(tree: &Tree) -> u64 {
    let mut h = DefaultHasher::new();
    tree.roots().hash(&mut h);
    for id in tree.all_preorder() {
        let n = tree.node(id);
        id.hash(&mut h);
        n.children.hash(&mut h);
        format!("{:?}{:?}", n.kind, n.attrs).hash(&mut h);
    }
    h.finish()
}
