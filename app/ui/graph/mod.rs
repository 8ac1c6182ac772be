//! The graph-based tree editor: the behavior tree drawn as boxes and edges on a pan/zoom canvas, with
//! selection, context menus and drag-and-drop that report edits as [`GraphAction`]s.
//!
//! The [`Tree`] stays the source of truth: the editor keeps a copy of the tree it last drew (to notice
//! changes) and never edits the tree itself; the app applies the returned actions through
//! [`crate::tree::Editor`].
//!
//! The editor owns its view: pan (drag on empty canvas, the wheel, the minimap) and zoom (ctrl + wheel
//! or pinch). Node positions come from our own compact layout ([`fit_layout`]), computed only when the
//! tree, the folded subtrees or the view's size change; each frame draws only the nodes and edges in
//! view. Subtrees fold and unfold (a toggle on every branch, the context menu); on load, on resize
//! and on "Fit to view" the editor folds the deepest subtrees until the tree fits the view with
//! legible labels ([`auto_collapse`]). Ctrl+F searches the nodes' text.

mod edit;
mod layout;
mod look;
mod minimap;
mod search;

pub use edit::{can_take_child, change_kinds, drop_target, wrap_kinds};
pub use layout::{
    arranged_layout, auto_collapse, best_fit_zoom, edge_lines, fit_layout, ordered_roots,
    shown_tree, signature, tidy_layout, Arranged,
};
pub use look::{state_color, Look, Outline, FAILED, IDLE, MATCH, RUNNING, SUCCEEDED};

use crate::appcore::TreeEdit;
use crate::exec::State;
use crate::tree::{NodeId, Tree};
use egui::{
    CursorIcon, Id, Key, Modifiers, PointerButton, Pos2, Rect, Sense, Shape, Stroke, Ui, Vec2,
};
use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// What the editor needs each frame besides the tree: live and verifier data to draw on the nodes.
pub struct GraphInput<'a> {
    /// The tree to draw.
    pub tree: &'a Tree,
    /// Live status per tree node (`None` = not running); sets the fill colour.
    pub states: &'a dyn Fn(NodeId) -> Option<State>,
    /// Nodes changed since the last version: drawn with a red dashed outline.
    pub changed: &'a HashSet<NodeId>,
    /// Nodes with a breakpoint: drawn with a red dot.
    pub breakpoints: &'a HashSet<NodeId>,
    /// Verifier findings per node: a warning triangle, and the text as a tooltip.
    pub findings: &'a HashMap<NodeId, String>,
    /// Action/condition names the scene's definitions offer, listed in the "Add action/condition" menus.
    pub names: &'a [String],
}

/// An edit or selection the user asked for; the app applies it (the editor never changes the tree).
#[derive(Debug, Clone, PartialEq)]
pub enum GraphAction {
    /// The user clicked (or right-clicked) this node.
    Select(NodeId),
    /// An edit of the tree's structure (insert, delete, move, wrap, unwrap, change kind), sent to the core
    /// as [`crate::appcore::Command::EditTree`].
    Edit(TreeEdit),
    /// Set or clear a breakpoint on the node.
    ToggleBreakpoint(NodeId),
}

/// Canvas (layout) coordinates to screen coordinates for the last frame drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transform {
    origin: Pos2,
    zoom: f32,
    pan: Vec2,
}

impl Transform {
    fn to_screen(self, p: Pos2) -> Pos2 {
        self.origin + p.to_vec2() * self.zoom + self.pan
    }

    fn to_canvas(self, p: Pos2) -> Pos2 {
        ((p - self.origin - self.pan) / self.zoom).to_pos2()
    }

    fn rect_to_screen(self, r: Rect) -> Rect {
        Rect::from_min_max(self.to_screen(r.min), self.to_screen(r.max))
    }

    fn rect_to_canvas(self, r: Rect) -> Rect {
        Rect::from_min_max(self.to_canvas(r.min), self.to_canvas(r.max))
    }
}

static NEXT_VIEW: AtomicU64 = AtomicU64::new(0);

/// The smallest label the fitted view draws, in physical pixels: fitting never zooms out further.
pub const MIN_LABEL_PX: f32 = 12.0;

/// Space kept around the tree when it is fitted to the view, in canvas units.
const FIT_MARGIN: f32 = 6.0;

/// The zoom range of the view.
const ZOOM_RANGE: (f32, f32) = (0.1, 4.0);

/// One node as drawn on screen (see [`GraphEditor::nodes_on_screen`]).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeOnScreen {
    /// The tree node.
    pub id: NodeId,
    /// Its first line of text (keyword or call name).
    pub label: String,
    /// Its box, in screen points.
    pub rect: Rect,
    /// The label's font size, in screen points (times pixels-per-point for physical pixels).
    pub label_size: f32,
    /// How many nodes are folded into it (0 unless it is collapsed).
    pub hidden: usize,
}

/// What the editor drew in its last frame, kept in egui's memory so anything holding the
/// [`egui::Context`] (a test driving the whole app) can read it: see [`GraphEditor::last_frame`].
#[derive(Debug, Clone, PartialEq)]
pub struct GraphFrame {
    /// The graph's canvas on screen.
    pub view: Rect,
    /// Every shown node (collapsed ones included), in tree order.
    pub nodes: Vec<NodeOnScreen>,
    /// The minimap's rectangle, when it is shown.
    pub minimap: Option<Rect>,
    /// How many nodes the tree has in all (shown plus folded).
    pub total: usize,
}

/// The graph editor widget: keeps the layout, the view, the folded subtrees, the search and the
/// selection between frames.
pub struct GraphEditor {
    id: Id,
    /// The tree last drawn, to notice any change.
    tree: Option<Tree>,
    /// Bumped whenever `tree` changes.
    rev: u64,
    order: Vec<NodeId>,
    looks: HashMap<NodeId, Look>,
    open_size: HashMap<NodeId, Vec2>,
    closed_size: HashMap<NodeId, Vec2>,
    haystack: Vec<(NodeId, String)>,
    collapsed: HashSet<NodeId>,
    /// The part of `collapsed` folded to fit the view (refolded on the next fit).
    auto: HashSet<NodeId>,
    /// Nodes the user unfolded: fitting leaves them open.
    opened: HashSet<NodeId>,
    /// Each folded node's shown ancestor.
    owner: HashMap<NodeId, NodeId>,
    shown: Vec<NodeId>,
    arranged: Arranged,
    bounds: Option<Rect>,
    laid_for: Option<Vec2>,
    layout_dirty: bool,
    layout_rev: u64,
    zoom: f32,
    pan: Vec2,
    pan_drag: Option<(Vec2, Pos2)>,
    view_rect: Option<Rect>,
    followed: Option<NodeId>,
    selected: Option<NodeId>,
    fit_pending: bool,
    center_on: Option<NodeId>,
    menu_node: Option<NodeId>,
    press: Option<NodeId>,
    transform: Option<Transform>,
    minimap: Option<Rect>,
    search: search::Search,
    reported: Option<(u64, Transform, Option<Rect>)>,
}

impl Default for GraphEditor {
    fn default() -> Self {
        Self::new()
    }
}

impl GraphEditor {
    /// An editor with nothing selected; the first frame fits the tree to the view.
    pub fn new() -> Self {
        let n = NEXT_VIEW.fetch_add(1, Ordering::Relaxed);
        GraphEditor {
            id: Id::new(("bt_graph_editor", n)),
            tree: None,
            rev: 0,
            order: Vec::new(),
            looks: HashMap::new(),
            open_size: HashMap::new(),
            closed_size: HashMap::new(),
            haystack: Vec::new(),
            collapsed: HashSet::new(),
            auto: HashSet::new(),
            opened: HashSet::new(),
            owner: HashMap::new(),
            shown: Vec::new(),
            arranged: Arranged::default(),
            bounds: None,
            laid_for: None,
            layout_dirty: true,
            layout_rev: 0,
            zoom: 1.0,
            pan: Vec2::ZERO,
            pan_drag: None,
            view_rect: None,
            followed: None,
            selected: None,
            fit_pending: true,
            center_on: None,
            menu_node: None,
            press: None,
            transform: None,
            minimap: None,
            search: search::Search::default(),
            reported: None,
        }
    }

    /// The selected node, if any.
    pub fn selected(&self) -> Option<NodeId> {
        self.selected
    }

    /// Selects a node (for example one picked in the text editor), or clears the selection.
    pub fn select(&mut self, id: Option<NodeId>) {
        self.selected = id;
    }

    /// Recentres and zooms the view to show the whole tree, once, on the next frame (folding the
    /// deepest subtrees again if the tree does not fit with legible labels).
    pub fn fit(&mut self) {
        self.fit_pending = true;
    }

    /// Folds the subtree below `id` into one node (nothing happens for a node without children).
    pub fn collapse(&mut self, id: NodeId) {
        let has_kids = self
            .tree
            .as_ref()
            .is_some_and(|t| t.get(id).is_some_and(|n| !n.children.is_empty()));
        if has_kids && self.collapsed.insert(id) {
            self.layout_dirty = true;
        }
        self.auto.remove(&id);
        self.opened.remove(&id);
    }

    /// Unfolds `id` (its folded descendants stay folded).
    pub fn expand(&mut self, id: NodeId) {
        if self.collapsed.remove(&id) {
            self.layout_dirty = true;
        }
        self.auto.remove(&id);
        self.opened.insert(id);
    }

    /// Unfolds `id` and every node below it.
    pub fn expand_subtree(&mut self, id: NodeId) {
        let below = self
            .tree
            .as_ref()
            .map(|t| t.preorder(id))
            .unwrap_or_default();
        for n in below {
            if self.collapsed.contains(&n) {
                self.expand(n);
            }
        }
    }

    /// Unfolds every node.
    pub fn expand_all(&mut self) {
        let all: Vec<NodeId> = self.collapsed.iter().copied().collect();
        for n in all {
            self.expand(n);
        }
    }

    /// Whether the subtree below `id` is folded.
    pub fn is_collapsed(&self, id: NodeId) -> bool {
        self.collapsed.contains(&id)
    }

    /// The folded nodes (by the user or to fit the view).
    pub fn collapsed(&self) -> &HashSet<NodeId> {
        &self.collapsed
    }

    /// Opens the search bar with `query` typed (as Ctrl+F and typing do).
    pub fn open_search(&mut self, query: &str) {
        self.search.open = true;
        self.search.query = query.to_string();
        self.search.focus = true;
    }

    /// Whether the search bar is open.
    pub fn search_open(&self) -> bool {
        self.search.open
    }

    /// The fill a shown node was drawn with in the last frame: its state's colour, or the running
    /// colour for a collapsed node with the running node folded inside it.
    pub fn drawn_fill(&self, id: NodeId) -> Option<egui::Color32> {
        self.arranged.rects.get(&id)?;
        self.looks.get(&id).map(|l| l.fill)
    }

    /// The nodes matching the search (in tree order) and the index of the current one.
    pub fn search_matches(&self) -> (&[NodeId], Option<usize>) {
        (&self.search.matches, self.search.current)
    }

    /// Where node `id` is drawn (when not being dragged), in screen coordinates, as of the last frame;
    /// `None` for a node folded away.
    pub fn node_rect(&self, id: NodeId) -> Option<Rect> {
        let t = self.transform?;
        self.arranged.rects.get(&id).map(|r| t.rect_to_screen(*r))
    }

    /// The graph's canvas on screen (where nodes can be seen), as of the last frame.
    pub fn view_rect(&self) -> Option<Rect> {
        self.view_rect
    }

    /// The minimap on screen, when the last frame showed one (the tree is bigger than the view, and
    /// the view is at least 160x100 points).
    pub fn minimap_rect(&self) -> Option<Rect> {
        self.minimap
    }

    /// Every shown node as drawn in the last frame: screen rectangle and label size (both in points).
    /// Folded nodes are not listed; a collapsed node is, with the count folded into it.
    pub fn nodes_on_screen(&self) -> Vec<NodeOnScreen> {
        let Some(t) = self.transform else {
            return Vec::new();
        };
        let mut out: Vec<NodeOnScreen> = self
            .shown
            .iter()
            .filter_map(|id| {
                let look = self.looks.get(id)?;
                let r = self.arranged.rects.get(id)?;
                Some(NodeOnScreen {
                    id: *id,
                    label: look.title.clone(),
                    rect: t.rect_to_screen(*r),
                    label_size: look::TITLE_SIZE * t.zoom,
                    hidden: if self.collapsed.contains(id) {
                        look.hidden
                    } else {
                        0
                    },
                })
            })
            .collect();
        out.sort_by_key(|n| n.id);
        out
    }

    /// What the graph editor last drawn with `ctx` showed in its last frame (with several editors,
    /// the one drawn last).
    pub fn last_frame(ctx: &egui::Context) -> Option<Arc<GraphFrame>> {
        ctx.data(|d| d.get_temp::<Arc<GraphFrame>>(Id::new("bt_graph_editor_frame")))
    }

    /// The node drawn at screen position `pos`, as of the last frame.
    pub fn node_at(&self, pos: Pos2) -> Option<NodeId> {
        let t = self.transform?;
        self.node_at_canvas(t.to_canvas(pos))
    }

    fn node_at_canvas(&self, p: Pos2) -> Option<NodeId> {
        self.arranged
            .rects
            .iter()
            .find(|(_, r)| r.contains(p))
            .map(|(id, _)| *id)
    }

    /// The branch whose collapse toggle is at screen position `pos`.
    fn toggle_at(&self, pos: Pos2) -> Option<NodeId> {
        let t = self.transform?;
        let id = self.node_at(pos)?;
        let look = self.looks.get(&id)?;
        let r = t.rect_to_screen(*self.arranged.rects.get(&id)?);
        (look.branch && Look::toggle_rect(r, t.zoom).contains(pos)).then_some(id)
    }

    /// Takes a new tree: measures every node (open and folded), forgets folds of nodes that are gone.
    fn rebuild(&mut self, ctx: &egui::Context, tree: &Tree) {
        self.order = tree.all_preorder();
        // Descendant counts, children before parents.
        let mut below: HashMap<NodeId, usize> = HashMap::new();
        for &id in self.order.iter().rev() {
            let n: usize = tree
                .children(id)
                .iter()
                .map(|c| below.get(c).copied().unwrap_or(0) + 1)
                .sum();
            below.insert(id, n);
        }
        self.looks.clear();
        self.open_size.clear();
        self.closed_size.clear();
        self.haystack.clear();
        for &id in &self.order {
            let node = tree.node(id);
            let mut l = Look::of(id, node);
            l.hidden = below.get(&id).copied().unwrap_or(0);
            l.measure(ctx);
            self.open_size.insert(id, l.size);
            if l.branch {
                l.collapsed = true;
                l.measure(ctx);
                self.closed_size.insert(id, l.size);
                l.collapsed = false;
            }
            self.haystack.push((id, l.search_text(node)));
            self.looks.insert(id, l);
        }
        let branch = |id: &NodeId| tree.get(*id).is_some_and(|n| !n.children.is_empty());
        self.collapsed.retain(branch);
        self.auto.retain(branch);
        self.opened.retain(branch);
        self.tree = Some(tree.clone());
        self.rev += 1;
        self.layout_dirty = true;
    }

    fn size_of(&self, id: NodeId, folded: bool) -> Vec2 {
        let s = if folded {
            self.closed_size.get(&id)
        } else {
            None
        };
        s.or_else(|| self.open_size.get(&id))
            .copied()
            .unwrap_or(Vec2::ZERO)
    }

    /// Refolds to fit: drops the folds made for the last fit and folds what the view needs now.
    fn refold(&mut self, tree: &Tree, avail: Vec2, pixels_per_point: f32) {
        for n in self.auto.drain() {
            self.collapsed.remove(&n);
        }
        let legible = MIN_LABEL_PX / (look::TITLE_SIZE * pixels_per_point.max(0.1));
        let size = |id: NodeId, folded: bool| self.size_of(id, folded);
        let folded = auto_collapse(
            tree,
            &size,
            avail,
            FIT_MARGIN,
            legible,
            &self.collapsed,
            &self.opened,
        );
        self.auto = folded.difference(&self.collapsed).copied().collect();
        self.collapsed = folded;
        self.layout_dirty = true;
    }

    /// Lays the shown tree out for a view of `avail` points: side by side where that fits, children
    /// stacked in indented columns where the tree would otherwise be too big (see [`fit_layout`]).
    fn relayout(&mut self, tree: &Tree, avail: Vec2) {
        let shown = shown_tree(tree, &self.collapsed);
        let collapsed = &self.collapsed;
        let size = |id: NodeId| self.size_of(id, collapsed.contains(&id));
        self.arranged = fit_layout(&shown, &size, avail, FIT_MARGIN, 1.0);
        self.shown = shown.all_preorder();
        self.owner.clear();
        for &id in &self.shown {
            let folded = self.collapsed.contains(&id);
            if let Some(l) = self.looks.get_mut(&id) {
                l.collapsed = folded;
            }
            if folded {
                for d in tree.preorder(id).into_iter().skip(1) {
                    self.owner.insert(d, id);
                }
            }
        }
        self.bounds = self.arranged.bounds();
        self.laid_for = Some(avail);
        self.layout_dirty = false;
        self.layout_rev += 1;
    }

    /// The zoom and pan (relative to the widget) that show the whole layout in a widget of `size`.
    ///
    /// The zoom never goes below the one that draws labels [`MIN_LABEL_PX`] physical pixels tall: a
    /// tree too big for that is shown from its top-left corner (pan to see the rest).
    fn fit_transform(&self, size: Vec2, pixels_per_point: f32) -> Option<(f32, Vec2)> {
        let bounds = self.bounds?.expand(FIT_MARGIN);
        let legible = MIN_LABEL_PX / (look::TITLE_SIZE * pixels_per_point.max(0.1));
        let fit = (size.x / bounds.width()).min(size.y / bounds.height());
        if fit < legible {
            return Some((legible, -bounds.min.to_vec2() * legible));
        }
        let zoom = fit.min(1.25);
        Some((zoom, size / 2.0 - bounds.center().to_vec2() * zoom))
    }

    /// Unfolds every ancestor of `id` so it is shown.
    fn reveal(&mut self, tree: &Tree, id: NodeId) {
        for a in tree.ancestors(id) {
            if self.collapsed.contains(&a) {
                self.expand(a);
            }
        }
    }

    /// Search: jump to `id` (unfold its ancestors, select it, bring it into view).
    fn jump(&mut self, tree: &Tree, id: NodeId, actions: &mut Vec<GraphAction>) {
        self.reveal(tree, id);
        self.selected = Some(id);
        actions.push(GraphAction::Select(id));
        self.center_on = Some(id);
    }

    /// The keyboard and the search bar: Ctrl+F, Enter / Shift+Enter, F3 / Shift+F3, Escape.
    fn search_input(
        &mut self,
        ui: &mut Ui,
        tree: &Tree,
        rect: Rect,
        active: bool,
        actions: &mut Vec<GraphAction>,
    ) {
        let field = search::field_id(self.id);
        let typing = ui.ctx().memory(|m| m.has_focus(field));
        if active && ui.input_mut(|i| i.consume_key(Modifiers::COMMAND, Key::F)) {
            self.search.open = true;
            self.search.focus = true;
        }
        if !self.search.open {
            return;
        }
        let mut ask = None;
        if (active || typing) && ui.input(|i| i.key_pressed(Key::Escape)) {
            ask = Some(search::Ask::Close);
        }
        if active || typing {
            let f3 = ui.input_mut(|i| {
                if i.consume_key(Modifiers::SHIFT, Key::F3) {
                    Some(search::Ask::Prev)
                } else if i.consume_key(Modifiers::NONE, Key::F3) {
                    Some(search::Ask::Next)
                } else {
                    None
                }
            });
            ask = ask.or(f3);
        }
        if ask != Some(search::Ask::Close) {
            let bar = search::bar(ui.ctx(), self.id, rect, &mut self.search);
            ask = ask.or(bar);
        }
        self.search.update(self.rev, &self.haystack);
        match ask {
            Some(search::Ask::Close) => {
                self.search.close();
                ui.ctx().memory_mut(|m| m.surrender_focus(field));
            }
            Some(a) => {
                if let Some(id) = self.search.step(a == search::Ask::Next) {
                    self.jump(tree, id, actions);
                }
            }
            None => {}
        }
    }

    /// Draws the tree; returns what the user asked for. Never mutates the tree itself.
    pub fn show(&mut self, ui: &mut Ui, view: &GraphInput<'_>) -> Vec<GraphAction> {
        let tree = view.tree;
        let mut actions = Vec::new();
        if self.tree.as_ref() != Some(tree) {
            self.rebuild(ui.ctx(), tree);
        }
        let (rect, resp) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        let ppp = ui.ctx().pixels_per_point();
        let active = ui.rect_contains_pointer(rect) || resp.has_focus();
        self.search_input(ui, tree, rect, active, &mut actions);

        // On load, on a structural change, on a fold and when the view is resized: lay out for the
        // view's size; on load, on resize and on "Fit to view" also refold to fit and refit the view.
        let avail = rect.size();
        let resized = self
            .laid_for
            .is_some_and(|s| (s - avail).abs().max_elem() > 0.5);
        self.fit_pending |= resized;
        if self.fit_pending {
            self.refold(tree, avail, ppp);
        }
        if self.layout_dirty || self.laid_for.is_none() || resized {
            self.relayout(tree, avail);
        }
        if self.fit_pending {
            if let Some((zoom, pan)) = self.fit_transform(avail, ppp) {
                self.zoom = zoom;
                self.pan = pan;
            }
            self.fit_pending = false;
        }
        let live = |id: &Option<NodeId>| id.filter(|&n| tree.get(n).is_some());
        self.selected = live(&self.selected);
        self.menu_node = live(&self.menu_node);
        self.press = live(&self.press);

        // Bring a node searched for into view.
        if let Some(n) = self.center_on.take() {
            self.center(n, rect);
        }
        // Follow the run: when the running node changes and is out of view, bring it (or the
        // collapsed node it is folded into) to the centre, once per change.
        let mut running = None;
        let mut running_in: HashSet<NodeId> = HashSet::new();
        for &id in &self.order {
            if (view.states)(id) == Some(State::Running) {
                running = Some(id);
                if let Some(&o) = self.owner.get(&id) {
                    running_in.insert(o);
                }
            }
        }
        if running != self.followed && self.press.is_none() {
            self.followed = running;
            if let Some(r) = running {
                let shown = self.owner.get(&r).copied().unwrap_or(r);
                if let Some(on_screen) = self.screen_rect(shown, rect) {
                    if !rect.contains_rect(on_screen) {
                        self.center(shown, rect);
                    }
                }
            }
        }

        let t = Transform {
            origin: rect.min,
            zoom: self.zoom,
            pan: self.pan,
        };
        self.transform = Some(t);
        self.view_rect = Some(rect);

        // The node being dragged moves with the pointer, its subtree with it.
        let (pointer, press_origin, primary_down) = ui.input(|i| {
            (
                i.pointer.latest_pos(),
                i.pointer.press_origin(),
                i.pointer.primary_down(),
            )
        });
        let mut offset = Vec2::ZERO;
        let mut moving: HashSet<NodeId> = HashSet::new();
        if let (Some(d), Some(p), Some(o), true) = (self.press, pointer, press_origin, primary_down)
        {
            offset = (p - o) / t.zoom;
            moving = tree.preorder(d).into_iter().collect();
        }
        let drop = match (self.press, pointer) {
            (Some(d), Some(p)) if primary_down && offset.length() > 4.0 => {
                drop_target(tree, &self.arranged.rects, d, t.to_canvas(p))
            }
            _ => None,
        };

        // Live data onto the shown nodes.
        let matched: HashSet<NodeId> = self
            .search
            .matches
            .iter()
            .map(|m| self.owner.get(m).copied().unwrap_or(*m))
            .collect();
        let current = self
            .search
            .current
            .and_then(|i| self.search.matches.get(i).copied());
        for id in &self.shown {
            let Some(look) = self.looks.get_mut(id) else {
                continue;
            };
            let own = (view.states)(*id);
            look.fill = if running_in.contains(id) {
                look::RUNNING
            } else {
                state_color(own)
            };
            look.changed = view.changed.contains(id);
            look.breakpoint = view.breakpoints.contains(id);
            look.finding = view.findings.contains_key(id);
            look.selected = self.selected == Some(*id);
            look.drop_target = drop.is_some_and(|(p, _)| p == *id);
            look.matched = matched.contains(id);
            look.current = current == Some(*id);
        }

        // Edges, then node boxes (the dragged subtree last, on top); only what is in view.
        let painter = ui.painter_at(rect);
        let visible = t.rect_to_canvas(rect).expand(8.0);
        let edge = Stroke::new(1.5 * t.zoom.max(0.5), egui::Color32::from_gray(130));
        for (p, c, pts) in &self.arranged.edges {
            if moving.contains(c) {
                let (Some(a), Some(b)) = (self.arranged.rects.get(p), self.arranged.rects.get(c))
                else {
                    continue;
                };
                let pa = if moving.contains(p) {
                    offset
                } else {
                    Vec2::ZERO
                };
                painter.line_segment(
                    [
                        t.to_screen(a.center_bottom() + pa),
                        t.to_screen(b.center_top() + offset),
                    ],
                    edge,
                );
                continue;
            }
            let bb = Rect::from_points(pts);
            if !bb.expand(1.0).intersects(visible) {
                continue;
            }
            let screen: Vec<Pos2> = pts.iter().map(|q| t.to_screen(*q)).collect();
            painter.add(Shape::line(screen, edge));
        }
        let (fixed, dragged): (Vec<NodeId>, Vec<NodeId>) = self
            .shown
            .iter()
            .copied()
            .partition(|id| !moving.contains(id));
        for id in fixed.into_iter().chain(dragged) {
            let (Some(look), Some(r)) = (self.looks.get(&id), self.arranged.rects.get(&id)) else {
                continue;
            };
            let shift = if moving.contains(&id) {
                offset
            } else {
                Vec2::ZERO
            };
            let r = r.translate(shift);
            if r.intersects(visible) {
                painter.extend(look.shapes(ui.ctx(), t.rect_to_screen(r), t.zoom));
            }
        }
        if let Some((parent, index)) = drop {
            self.paint_insertion(&painter, tree, t, parent, index);
        }

        // The minimap, when the tree does not fit the view.
        self.minimap = None;
        let mut mini_resp = None;
        let roomy = rect.width() >= 160.0 && rect.height() >= 100.0;
        if let Some(b) = self.bounds.filter(|_| roomy) {
            if !rect.expand(1.0).contains_rect(t.rect_to_screen(b)) {
                let mini = minimap::Mini::new(rect, b.expand(FIT_MARGIN));
                let nodes = self.shown.iter().filter_map(|id| {
                    Some((*self.arranged.rects.get(id)?, self.looks.get(id)?.fill))
                });
                mini.paint(&painter, nodes, t.rect_to_canvas(rect));
                let r = ui.interact(mini.rect, self.id.with("minimap"), Sense::click_and_drag());
                self.minimap = Some(mini.rect);
                mini_resp = Some((mini, r));
            }
        }
        if let Some((mini, r)) = &mini_resp {
            let target = if r.is_pointer_button_down_on() || r.dragged() || r.clicked() {
                r.interact_pointer_pos()
            } else {
                None
            };
            if let Some(p) = target {
                let c = mini.to_canvas(p);
                self.pan = rect.center() - rect.min - c.to_vec2() * self.zoom;
            }
            if r.hovered() {
                ui.ctx().set_cursor_icon(CursorIcon::Crosshair);
            }
        }

        // Pointer input, hit-tested against the layout.
        let hovered = resp.hover_pos().and_then(|p| self.node_at(p));
        if self.press.is_some() {
            ui.ctx().set_cursor_icon(CursorIcon::Grabbing);
        } else if hovered.is_some() {
            ui.ctx().set_cursor_icon(CursorIcon::PointingHand);
        }
        if self.press.is_none() && resp.is_pointer_button_down_on() && primary_down {
            self.press = press_origin
                .filter(|&p| self.toggle_at(p).is_none())
                .and_then(|p| self.node_at(p));
        }
        if resp.clicked() {
            resp.request_focus();
            let at = resp.interact_pointer_pos();
            match at.and_then(|p| self.toggle_at(p)) {
                Some(n) if self.collapsed.contains(&n) => self.expand(n),
                Some(n) => self.collapse(n),
                None => {
                    self.selected = at.and_then(|p| self.node_at(p));
                    actions.extend(self.selected.map(GraphAction::Select));
                }
            }
        }
        if resp.secondary_clicked() {
            self.menu_node = resp.interact_pointer_pos().and_then(|p| self.node_at(p));
            if let Some(n) = self.menu_node {
                self.selected = Some(n);
                actions.push(GraphAction::Select(n));
            }
        }
        // Panning: drag on empty canvas.
        if resp.drag_started_by(PointerButton::Primary) && self.press.is_none() {
            self.pan_drag = press_origin.map(|o| (self.pan, o));
        }
        if let (Some((pan0, o)), Some(p)) = (self.pan_drag, pointer) {
            if primary_down && self.press.is_none() {
                self.pan = pan0 + (p - o);
            }
        }
        if resp.drag_stopped_by(PointerButton::Primary) {
            if let (Some(d), Some(p)) = (self.press, resp.interact_pointer_pos().or(pointer)) {
                if let Some((parent, index)) =
                    drop_target(tree, &self.arranged.rects, d, t.to_canvas(p))
                {
                    actions.push(GraphAction::Edit(TreeEdit::Move {
                        node: d,
                        parent,
                        index,
                    }));
                }
            }
        }
        if !primary_down {
            self.press = None;
            self.pan_drag = None;
        }

        let menu_node = self.menu_node;
        let mut fold: Option<Fold> = None;
        let collapsed = &self.collapsed;
        resp.context_menu(|ui| match menu_node {
            Some(n) => {
                edit::node_menu(
                    ui,
                    tree,
                    n,
                    view.names,
                    view.breakpoints.contains(&n),
                    &mut actions,
                );
                if !tree.children(n).is_empty() {
                    ui.separator();
                    let entry = if collapsed.contains(&n) {
                        ("Expand", Fold::Expand(n))
                    } else {
                        ("Collapse", Fold::Collapse(n))
                    };
                    if ui.button(entry.0).clicked() {
                        fold = Some(entry.1);
                        ui.close();
                    }
                    if ui.button("Expand all").clicked() {
                        fold = Some(Fold::ExpandSubtree(n));
                        ui.close();
                    }
                }
            }
            None => {
                if ui.button("Fit to view").clicked() {
                    fold = Some(Fold::Fit);
                    ui.close();
                }
                if !collapsed.is_empty() && ui.button("Expand all").clicked() {
                    fold = Some(Fold::ExpandAll);
                    ui.close();
                }
            }
        });
        match fold {
            Some(Fold::Collapse(n)) => self.collapse(n),
            Some(Fold::Expand(n)) => self.expand(n),
            Some(Fold::ExpandSubtree(n)) => self.expand_subtree(n),
            Some(Fold::ExpandAll) => self.expand_all(),
            Some(Fold::Fit) => self.fit(),
            None => {}
        }
        if let Some(n) = hovered.filter(|_| self.press.is_none()) {
            let finding = view.findings.get(&n);
            let look = self.looks.get(&n);
            let folded = self.collapsed.contains(&n);
            if finding.is_some() || look.is_some_and(|l| l.elided) || folded {
                let label = tree.node(n).kind.label();
                let text = look.map(|l| l.full_text()).unwrap_or_default();
                let hidden = look.map_or(0, |l| l.hidden);
                resp.clone().on_hover_ui_at_pointer(|ui| {
                    ui.strong(label);
                    if look.is_some_and(|l| l.elided) {
                        ui.label(text);
                    }
                    if folded {
                        ui.weak(format!(
                            "{hidden} nodes folded: the arrow at its left expands them"
                        ));
                    }
                    if let Some(f) = finding {
                        ui.label(f);
                    }
                });
            }
        }

        // The view: wheel pans, ctrl+wheel or pinch zooms about the pointer (from the next frame).
        if resp.hovered() {
            let (scroll, zoom_delta, zooming) = ui.input(|i| {
                (
                    i.smooth_scroll_delta,
                    i.zoom_delta(),
                    i.modifiers.command || i.zoom_delta() != 1.0,
                )
            });
            if zoom_delta != 1.0 {
                if let Some(p) = resp.hover_pos() {
                    let c = t.to_canvas(p);
                    self.zoom = (self.zoom * zoom_delta).clamp(ZOOM_RANGE.0, ZOOM_RANGE.1);
                    self.pan = p - rect.min - c.to_vec2() * self.zoom;
                }
            }
            if scroll != Vec2::ZERO && !zooming {
                self.pan += scroll;
            }
        }
        let t = Transform {
            origin: rect.min,
            zoom: self.zoom,
            pan: self.pan,
        };
        self.transform = Some(t);
        self.report(ui.ctx(), t);
        actions
    }

    /// Publishes what this frame showed (see [`GraphEditor::last_frame`]) when it changed.
    fn report(&mut self, ctx: &egui::Context, t: Transform) {
        let key = (self.layout_rev, t, self.minimap);
        if self.reported == Some(key) {
            return;
        }
        self.reported = Some(key);
        let frame = GraphFrame {
            view: self.view_rect.unwrap_or(Rect::NOTHING),
            nodes: self.nodes_on_screen(),
            minimap: self.minimap,
            total: self.order.len(),
        };
        ctx.data_mut(|d| d.insert_temp(Id::new("bt_graph_editor_frame"), Arc::new(frame)));
    }

    /// Where a shown node is on screen with the current view.
    fn screen_rect(&self, id: NodeId, rect: Rect) -> Option<Rect> {
        let t = Transform {
            origin: rect.min,
            zoom: self.zoom,
            pan: self.pan,
        };
        self.arranged.rects.get(&id).map(|r| t.rect_to_screen(*r))
    }

    /// Pans so node `id` is in the middle of the view (when it is not wholly in view already).
    fn center(&mut self, id: NodeId, rect: Rect) {
        if let Some(on_screen) = self.screen_rect(id, rect) {
            if !rect.contains_rect(on_screen) {
                self.pan += rect.center() - on_screen.center();
            }
        }
    }

    /// A bar where a dropped node would land among `parent`'s children.
    fn paint_insertion(
        &self,
        painter: &egui::Painter,
        tree: &Tree,
        t: Transform,
        parent: NodeId,
        index: usize,
    ) {
        let rects = &self.arranged.rects;
        let kids: Vec<Rect> = tree
            .children(parent)
            .iter()
            .filter_map(|c| rects.get(c).copied())
            .collect();
        let Some(pr) = rects.get(&parent) else {
            return;
        };
        let column = kids.len() > 1 && kids[1].top() >= kids[0].bottom();
        let (a, b) = if column {
            // Stacked children: a horizontal bar between two rows.
            let y = match (kids.get(index.wrapping_sub(1)), kids.get(index)) {
                (Some(a), Some(b)) if b.top() > a.bottom() => (a.bottom() + b.top()) / 2.0,
                (Some(a), _) => a.bottom() + layout::STACK_GAP / 2.0,
                (None, Some(b)) => b.top() - layout::STACK_GAP / 2.0,
                (None, None) => pr.bottom() + 4.0,
            };
            let x = kids
                .get(index.min(kids.len().saturating_sub(1)))
                .map_or(pr.left(), |k| k.left());
            (Pos2::new(x, y), Pos2::new(x + 60.0, y))
        } else {
            let (x, top, bottom) = match (kids.get(index.wrapping_sub(1)), kids.get(index)) {
                (Some(a), Some(b)) => ((a.right() + b.left()) / 2.0, a.top(), a.bottom()),
                (Some(a), None) => (a.right() + layout::H_GAP / 2.0, a.top(), a.bottom()),
                (None, Some(b)) => (b.left() - layout::H_GAP / 2.0, b.top(), b.bottom()),
                (None, None) => (
                    pr.center().x,
                    pr.bottom() + 6.0,
                    pr.bottom() + layout::V_GAP - 6.0,
                ),
            };
            (Pos2::new(x, top), Pos2::new(x, bottom))
        };
        painter.line_segment(
            [t.to_screen(a), t.to_screen(b)],
            Stroke::new(3.0, egui::Color32::from_rgb(80, 170, 255)),
        );
    }
}

/// A fold the context menu asked for.
#[derive(Debug, Clone, Copy)]
enum Fold {
    Collapse(NodeId),
    Expand(NodeId),
    ExpandSubtree(NodeId),
    ExpandAll,
    Fit,
}
