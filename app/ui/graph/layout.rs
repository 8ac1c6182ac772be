//! The tidy top-down tree layout and the structural signature that says when to redo it.
//!
//! Pure functions of a [`Tree`] and the node sizes: no egui context needed, so they can be tested alone.

use crate::tree::{NodeId, Tree};
use egui::{Pos2, Rect, Vec2};
use std::collections::hash_map::DefaultHasher;
use std::collections::{HashMap, HashSet};
use std::hash::{Hash, Hasher};
use std::rc::Rc;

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

/// Space between a stacked child's left edge and its parent's left edge, in canvas units; also the
/// space between two columns of stacked children (the column's connector runs in its middle).
pub const INDENT: f32 = 18.0;
/// Vertical space between stacked children (and between a parent and its first stacked child).
pub const STACK_GAP: f32 = 5.0;
/// Vertical space between a parent and its children laid side by side, in the compact layout.
pub const ROW_GAP: f32 = 24.0;
/// The most columns a node's stacked children wrap into.
pub const MAX_COLUMNS: usize = 4;

/// A layout chosen to fit a view: each shown node's rectangle in canvas coordinates, which nodes have
/// their children stacked (an indented list, wrapped into columns) instead of side by side, and the
/// edges as polylines.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Arranged {
    /// Every node's rectangle.
    pub rects: HashMap<NodeId, Rect>,
    /// Nodes whose children are stacked below them, indented.
    pub stacked: HashSet<NodeId>,
    /// How many columns each stacked node's children wrap into (1 = one indented list).
    pub columns: HashMap<NodeId, usize>,
    /// One polyline per parent-child edge, in canvas coordinates: `(parent, child, points)`.
    pub edges: Vec<(NodeId, NodeId, Vec<Pos2>)>,
}

impl Arranged {
    /// The rectangle around every node, if there is any.
    pub fn bounds(&self) -> Option<Rect> {
        self.rects.values().copied().reduce(|a, b| a.union(b))
    }
}

/// The children of `kids` split into `cols` columns in order (the first columns one longer).
fn split_columns<T: Copy>(kids: &[T], cols: usize) -> Vec<&[T]> {
    let cols = cols.clamp(1, kids.len().max(1));
    let per = kids.len().div_ceil(cols).max(1);
    kids.chunks(per).collect()
}

/// Lays the tree out with the children of the `columns` nodes stacked below them in that many indented
/// columns and every other node's children side by side below it (parent centred over them), roots
/// side by side.
///
/// Unlike [`tidy_layout`] each subtree is a self-contained block, so the two arrangements mix freely.
pub fn arranged_layout(
    tree: &Tree,
    size: &dyn Fn(NodeId) -> Vec2,
    columns: &HashMap<NodeId, usize>,
) -> HashMap<NodeId, Rect> {
    let roots = ordered_roots(tree);
    let mut blocks: HashMap<NodeId, Vec2> = HashMap::new();
    for &r in &roots {
        block_size(tree, r, size, columns, &mut blocks);
    }
    let mut out = HashMap::new();
    let mut left = 0.0;
    for &r in &roots {
        let Some(b) = blocks.get(&r).copied() else {
            continue;
        };
        place_block(
            tree,
            r,
            Pos2::new(left, 0.0),
            size,
            columns,
            &blocks,
            &mut out,
        );
        left += b.x + ROOT_GAP;
    }
    out
}

fn block_size(
    tree: &Tree,
    id: NodeId,
    size: &dyn Fn(NodeId) -> Vec2,
    columns: &HashMap<NodeId, usize>,
    blocks: &mut HashMap<NodeId, Vec2>,
) -> Option<Vec2> {
    tree.get(id)?;
    let own = size(id);
    let kids: Vec<Vec2> = tree
        .children(id)
        .iter()
        .filter_map(|&c| block_size(tree, c, size, columns, blocks))
        .collect();
    let b = if kids.is_empty() {
        own
    } else if let Some(&cols) = columns.get(&id) {
        let mut w = 0.0;
        let mut h: f32 = 0.0;
        let parts = split_columns(&kids, cols);
        for col in &parts {
            w += col.iter().map(|k| k.x).fold(0.0, f32::max) + INDENT;
            h = h.max(col.iter().map(|k| k.y + STACK_GAP).sum());
        }
        Vec2::new(own.x.max(w), own.y + h)
    } else {
        let w = kids.iter().map(|k| k.x).sum::<f32>() + H_GAP * (kids.len() - 1) as f32;
        let h = kids.iter().map(|k| k.y).fold(0.0, f32::max);
        Vec2::new(own.x.max(w), own.y + ROW_GAP + h)
    };
    blocks.insert(id, b);
    Some(b)
}

/// Places the block of `id` with its top-left corner at `at`; returns the node's centre x.
fn place_block(
    tree: &Tree,
    id: NodeId,
    at: Pos2,
    size: &dyn Fn(NodeId) -> Vec2,
    columns: &HashMap<NodeId, usize>,
    blocks: &HashMap<NodeId, Vec2>,
    out: &mut HashMap<NodeId, Rect>,
) -> f32 {
    let own = size(id);
    let width = blocks.get(&id).map_or(own.x, |b| b.x);
    let kids: Vec<(NodeId, Vec2)> = tree
        .children(id)
        .iter()
        .filter_map(|&c| blocks.get(&c).map(|b| (c, *b)))
        .collect();
    if let (Some(&cols), false) = (columns.get(&id), kids.is_empty()) {
        out.insert(id, Rect::from_min_size(at, own));
        let mut x = at.x + INDENT;
        for col in split_columns(&kids, cols) {
            let mut y = at.y + own.y + STACK_GAP;
            for &(c, b) in col {
                place_block(tree, c, Pos2::new(x, y), size, columns, blocks, out);
                y += b.y + STACK_GAP;
            }
            x += col.iter().map(|(_, b)| b.x).fold(0.0, f32::max) + INDENT;
        }
        return at.x + own.x / 2.0;
    }
    let block: f32 = if kids.is_empty() {
        0.0
    } else {
        kids.iter().map(|(_, b)| b.x).sum::<f32>() + H_GAP * (kids.len() - 1) as f32
    };
    let mut x = at.x + (width - block) / 2.0;
    let top = at.y + own.y + ROW_GAP;
    let mut centres = Vec::new();
    for (c, b) in kids {
        centres.push(place_block(
            tree,
            c,
            Pos2::new(x, top),
            size,
            columns,
            blocks,
            out,
        ));
        x += b.x + H_GAP;
    }
    let cx = match (centres.first(), centres.last()) {
        (Some(a), Some(b)) => ((a + b) / 2.0).clamp(at.x + own.x / 2.0, at.x + width - own.x / 2.0),
        _ => at.x + width / 2.0,
    };
    out.insert(
        id,
        Rect::from_min_size(Pos2::new(cx - own.x / 2.0, at.y), own),
    );
    cx
}

/// The edges of a laid-out tree as polylines: straight from a parent's bottom centre to a child's top
/// centre when the children are side by side; for stacked children, an elbow from a spine left of each
/// column (the first column's spine starts under the parent, the others hang from a short bus).
pub fn edge_lines(
    tree: &Tree,
    rects: &HashMap<NodeId, Rect>,
    columns: &HashMap<NodeId, usize>,
) -> Vec<(NodeId, NodeId, Vec<Pos2>)> {
    let mut out = Vec::new();
    for id in tree.all_preorder() {
        let Some(p) = rects.get(&id) else {
            continue;
        };
        let kids: Vec<NodeId> = tree
            .children(id)
            .iter()
            .copied()
            .filter(|c| rects.contains_key(c))
            .collect();
        match columns.get(&id) {
            Some(&cols) => {
                let trunk = p.left() + INDENT / 2.0;
                let bus = p.bottom() + STACK_GAP / 2.0;
                for (j, col) in split_columns(&kids, cols).into_iter().enumerate() {
                    let Some(first) = col.first().and_then(|c| rects.get(c)) else {
                        continue;
                    };
                    let spine = first.left() - INDENT / 2.0;
                    for c in col {
                        let k = rects[c];
                        let y = k.center().y;
                        let pts = if j == 0 {
                            vec![
                                Pos2::new(trunk, p.bottom()),
                                Pos2::new(trunk, y),
                                Pos2::new(k.left(), y),
                            ]
                        } else {
                            vec![
                                Pos2::new(trunk, p.bottom()),
                                Pos2::new(trunk, bus),
                                Pos2::new(spine, bus),
                                Pos2::new(spine, y),
                                Pos2::new(k.left(), y),
                            ]
                        };
                        out.push((id, *c, pts));
                    }
                }
            }
            None => {
                for c in kids {
                    out.push((id, c, vec![p.center_bottom(), rects[&c].center_top()]));
                }
            }
        }
    }
    out
}

/// The stacked nodes of one arrangement, shared between arrangements (cloning is O(1)).
#[derive(Debug)]
enum Trail {
    Empty,
    Mark(NodeId, usize, Rc<Trail>),
    Join(Rc<Trail>, Rc<Trail>),
}

impl Trail {
    fn collect(self: &Rc<Trail>, out: &mut HashMap<NodeId, usize>) {
        let mut stack = vec![self.clone()];
        while let Some(t) = stack.pop() {
            match &*t {
                Trail::Empty => {}
                Trail::Mark(id, c, rest) => {
                    out.insert(*id, *c);
                    stack.push(rest.clone());
                }
                Trail::Join(a, b) => {
                    stack.push(a.clone());
                    stack.push(b.clone());
                }
            }
        }
    }
}

/// One way to arrange a subtree: its block size and the nodes stacked in it.
#[derive(Debug, Clone)]
struct Choice {
    size: Vec2,
    /// How many nodes are stacked (ties go to fewer).
    count: usize,
    trail: Rc<Trail>,
}

impl Choice {
    fn new(size: Vec2) -> Choice {
        Choice {
            size,
            count: 0,
            trail: Rc::new(Trail::Empty),
        }
    }
}

/// The arrangements of the whole tree (all roots side by side), Pareto-best in width and height.
fn whole_choices(tree: &Tree, size: &dyn Fn(NodeId) -> Vec2) -> Vec<Choice> {
    let mut whole = vec![Choice::new(Vec2::new(-ROOT_GAP, 0.0))];
    for r in ordered_roots(tree) {
        if tree.get(r).is_none() {
            continue;
        }
        let opts = choices(tree, r, size);
        whole = combine(&whole, &opts, |a, b| {
            Vec2::new(a.x + ROOT_GAP + b.x, a.y.max(b.y))
        });
    }
    whole
}

/// The zoom at which a block of `size` (plus `margin` around it) fits a view of `avail` points.
fn fit_zoom(size: Vec2, avail: Vec2, margin: f32) -> f32 {
    let b = size.max(Vec2::ZERO) + Vec2::splat(2.0 * margin);
    (avail.x / b.x.max(1.0)).min(avail.y / b.y.max(1.0))
}

/// The largest zoom at which some arrangement of the tree fits a view of `avail` points.
pub fn best_fit_zoom(tree: &Tree, size: &dyn Fn(NodeId) -> Vec2, avail: Vec2, margin: f32) -> f32 {
    whole_choices(tree, size)
        .iter()
        .map(|c| fit_zoom(c.size, avail, margin))
        .fold(0.0, f32::max)
}

/// Chooses which nodes to stack (and in how many columns) so the tree fits a view of `avail` points at
/// the largest zoom.
///
/// For every subtree it keeps the Pareto-best block sizes (width against height) over the choices
/// "children side by side" and "children stacked in 1 to [`MAX_COLUMNS`] columns", so the choice is
/// exact up to [`OPTION_CAP`] sizes per subtree. Of the arrangements whose fit zoom reaches `enough`
/// (or the best one if none does) it takes the one with the fewest stacked nodes: the classic top-down
/// tree whenever it fits. Run it when the tree or the view size changes, not every frame.
pub fn fit_layout(
    tree: &Tree,
    size: &dyn Fn(NodeId) -> Vec2,
    avail: Vec2,
    margin: f32,
    enough: f32,
) -> Arranged {
    let whole = whole_choices(tree, size);
    let score = |c: &Choice| fit_zoom(c.size, avail, margin).min(enough);
    let best = whole.iter().map(score).fold(f32::NEG_INFINITY, f32::max);
    let pick = whole
        .iter()
        .filter(|c| score(c) >= best - 1e-4)
        .min_by_key(|c| c.count);
    let mut columns = HashMap::new();
    if let Some(c) = pick {
        c.trail.collect(&mut columns);
    }
    let rects = arranged_layout(tree, size, &columns);
    let edges = edge_lines(tree, &rects, &columns);
    Arranged {
        rects,
        stacked: columns.keys().copied().collect(),
        columns,
        edges,
    }
}

/// How many block sizes [`fit_layout`] keeps per subtree.
pub const OPTION_CAP: usize = 24;

/// The Pareto-best arrangements of the subtree of `id` (narrowest first).
fn choices(tree: &Tree, id: NodeId, size: &dyn Fn(NodeId) -> Vec2) -> Vec<Choice> {
    let own = size(id);
    let kids: Vec<Vec<Choice>> = tree
        .children(id)
        .iter()
        .filter(|&&c| tree.get(c).is_some())
        .map(|&c| choices(tree, c, size))
        .collect();
    if kids.is_empty() {
        return vec![Choice::new(own)];
    }
    let mut across = vec![Choice::new(Vec2::new(-H_GAP, 0.0))];
    for k in &kids {
        across = combine(&across, k, |a, b| {
            Vec2::new(a.x + H_GAP + b.x, a.y.max(b.y))
        });
    }
    let mut all: Vec<Choice> = across
        .into_iter()
        .map(|c| Choice {
            size: Vec2::new(own.x.max(c.size.x), own.y + ROW_GAP + c.size.y),
            ..c
        })
        .collect();
    let mut seen = HashSet::new();
    for cols in 1..=MAX_COLUMNS.min(kids.len()) {
        let parts = split_columns(&kids.iter().collect::<Vec<_>>(), cols)
            .into_iter()
            .map(|p| p.to_vec())
            .collect::<Vec<_>>();
        // Two column counts that split the children the same way are one arrangement.
        if !seen.insert(parts.len()) {
            continue;
        }
        let mut row = vec![Choice::new(Vec2::ZERO)];
        for part in &parts {
            let mut column = vec![Choice::new(Vec2::ZERO)];
            for k in part {
                column = combine(&column, k, |a, b| {
                    Vec2::new(a.x.max(b.x), a.y + STACK_GAP + b.y)
                });
            }
            row = combine(&row, &column, |a, b| {
                Vec2::new(a.x + INDENT + b.x, a.y.max(b.y))
            });
        }
        let n = parts.len();
        all.extend(row.into_iter().map(|c| Choice {
            size: Vec2::new(own.x.max(c.size.x), own.y + c.size.y),
            count: c.count + 1,
            trail: Rc::new(Trail::Mark(id, n, c.trail)),
        }));
    }
    pareto(all)
}

/// Every pairing of an arrangement from `a` with one from `b`, sized by `join`, Pareto-pruned.
fn combine(a: &[Choice], b: &[Choice], join: impl Fn(Vec2, Vec2) -> Vec2) -> Vec<Choice> {
    let mut out = Vec::with_capacity(a.len() * b.len());
    for x in a {
        for y in b {
            let trail = match (&*x.trail, &*y.trail) {
                (Trail::Empty, _) => y.trail.clone(),
                (_, Trail::Empty) => x.trail.clone(),
                _ => Rc::new(Trail::Join(x.trail.clone(), y.trail.clone())),
            };
            out.push(Choice {
                size: join(x.size, y.size),
                count: x.count + y.count,
                trail,
            });
        }
    }
    pareto(out)
}

/// Keeps the arrangements no other one beats in both width and height (ties: fewer stacked nodes),
/// thinned evenly to [`OPTION_CAP`], narrowest first.
fn pareto(mut all: Vec<Choice>) -> Vec<Choice> {
    all.sort_by(|p, q| {
        p.size
            .x
            .total_cmp(&q.size.x)
            .then(p.size.y.total_cmp(&q.size.y))
            .then(p.count.cmp(&q.count))
    });
    // The arrangement with the fewest stacked nodes (the classic tree) stays even when another one is
    // both narrower and shorter, so the classic tree can be chosen whenever it fits.
    let fewest = all
        .iter()
        .min_by(|p, q| {
            p.count
                .cmp(&q.count)
                .then((p.size.x * p.size.y).total_cmp(&(q.size.x * q.size.y)))
        })
        .cloned();
    let mut front: Vec<Choice> = Vec::new();
    for c in all {
        if front.last().is_none_or(|l| c.size.y < l.size.y - 1e-3) {
            front.push(c);
        }
    }
    if front.len() > OPTION_CAP {
        let n = front.len();
        let keep: Vec<usize> = (0..OPTION_CAP)
            .map(|i| i * (n - 1) / (OPTION_CAP - 1))
            .collect();
        front = keep.into_iter().map(|i| front[i].clone()).collect();
    }
    if let Some(f) = fewest {
        if front.iter().all(|c| c.count > f.count) {
            let at = front.partition_point(|c| c.size.x < f.size.x);
            front.insert(at, f);
        }
    }
    front
}

/// The tree as shown with the nodes in `collapsed` folded: a copy whose collapsed nodes have no
/// children (the hidden nodes stay in the arena, unreachable from the roots).
pub fn shown_tree(tree: &Tree, collapsed: &HashSet<NodeId>) -> Tree {
    let mut t = tree.clone();
    for &id in collapsed {
        if let Some(n) = t.get_mut(id) {
            n.children.clear();
        }
    }
    t
}

/// Which nodes to fold so the tree fits a view of `avail` points at zoom `legible` or more.
///
/// Starts from `collapsed` (the user's folds, always kept) and never folds a root, a root's own
/// children ([`MIN_AUTO_DEPTH`]) or a node in `open` (the user unfolded it). If the tree does not fit,
/// it folds every branch at the deepest level that has branches, then the level above as well, and so
/// on, until it fits; then it unfolds the nodes of the last level folded again one at a time, in tree
/// order (at most [`AUTO_TRIES`]), keeping each that still fits. `size(id, folded)` is a node's box
/// open or folded. Returns the nodes to fold (a superset of `collapsed`); when nothing fits, every
/// foldable node is folded (and the view shows the tree from its top left, with the minimap).
pub fn auto_collapse(
    tree: &Tree,
    size: &dyn Fn(NodeId, bool) -> Vec2,
    avail: Vec2,
    margin: f32,
    legible: f32,
    collapsed: &HashSet<NodeId>,
    open: &HashSet<NodeId>,
) -> HashSet<NodeId> {
    let fits = |c: &HashSet<NodeId>| {
        let shown = shown_tree(tree, c);
        let sz = |id: NodeId| size(id, c.contains(&id));
        best_fit_zoom(&shown, &sz, avail, margin) >= legible - 1e-4
    };
    if fits(collapsed) {
        return collapsed.clone();
    }
    // Foldable branches by depth (roots are depth 0 and never folded).
    let mut levels: Vec<Vec<NodeId>> = Vec::new();
    for r in ordered_roots(tree) {
        let mut stack = vec![(r, 0usize)];
        while let Some((n, d)) = stack.pop() {
            if tree.get(n).is_none() || collapsed.contains(&n) {
                continue;
            }
            let kids = tree.children(n);
            if d > 0 && !kids.is_empty() && !open.contains(&n) {
                if levels.len() <= d {
                    levels.resize(d + 1, Vec::new());
                }
                levels[d].push(n);
            }
            for &c in kids.iter().rev() {
                stack.push((c, d + 1));
            }
        }
    }
    let mut folded = collapsed.clone();
    // The roots' own children stay open: folding them would leave a root and one badge.
    for d in (MIN_AUTO_DEPTH..levels.len()).rev() {
        folded.extend(levels[d].iter().copied());
        if fits(&folded) {
            // Unfold this level's nodes again where there is room, first ones first.
            for &n in levels[d].iter().take(AUTO_TRIES) {
                folded.remove(&n);
                if !fits(&folded) {
                    folded.insert(n);
                }
            }
            return folded;
        }
    }
    folded
}

/// The shallowest depth [`auto_collapse`] folds (roots are depth 0): a root's own children stay open.
pub const MIN_AUTO_DEPTH: usize = 2;

/// How many nodes [`auto_collapse`] tries to unfold again after the level that made the tree fit.
pub const AUTO_TRIES: usize = 32;
