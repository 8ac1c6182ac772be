//! The graph-based tree editor: the behavior tree drawn as boxes and edges on a pan/zoom canvas, with
//! selection, context menus and drag-and-drop that report edits as [`GraphAction`]s.
//!
//! The [`Tree`] stays the source of truth: the editor keeps an egui_graphs [`Graph`] view of it, patched
//! when the tree's structure changes, and never edits the tree itself; the app applies the returned
//! actions through [`crate::tree::Editor`].
//!
//! egui_graphs supplies the view graph, the edges, pan (drag on empty canvas) and zoom (ctrl + wheel or
//! pinch), and keeps the view transform in egui memory. Node positions come from our own tidy layout
//! ([`tidy_layout`]); egui_graphs' built-in layouts are never run. The node boxes are drawn by this
//! module on top of the graph, and hit-testing, dragging and dropping use the layout's rectangles.

mod edit;
mod layout;
mod look;

pub use edit::{can_take_child, change_kinds, drop_target, wrap_kinds};
pub use layout::{arranged_layout, fit_layout, ordered_roots, signature, tidy_layout, Arranged};
pub use look::{state_color, Look, Outline, FAILED, IDLE, RUNNING, SUCCEEDED};

use crate::exec::State;
use crate::tree::{NodeId, NodeKind, Tree};
use egui::{CursorIcon, PointerButton, Pos2, Rect, Stroke, Ui, Vec2};
use egui_graphs::{
    Graph, GraphView, LayoutRandom, LayoutStateRandom, MetadataFrame, SettingsInteraction,
    SettingsNavigation, SettingsStyle,
};
use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicU64, Ordering};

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
    /// Insert a new node of `kind` under `parent` at `index`.
    Insert {
        /// The new node's parent.
        parent: NodeId,
        /// Its place among the parent's children.
        index: usize,
        /// What the new node is.
        kind: NodeKind,
    },
    /// Delete the node and its subtree.
    Delete(NodeId),
    /// Move a node (with its subtree) under `parent` at `index`, counted as
    /// [`crate::tree::Editor::move_node`] expects (the parent's children before the move).
    Move {
        /// The node moved.
        node: NodeId,
        /// Its new parent.
        parent: NodeId,
        /// Its new index, before-the-move counting.
        index: usize,
    },
    /// Wrap the node in a new decorator or composite of `kind`.
    Wrap {
        /// The node wrapped.
        node: NodeId,
        /// The wrapper's kind.
        kind: NodeKind,
    },
    /// Replace a node that has one child by that child.
    Unwrap(NodeId),
    /// Change a node's kind, keeping its children.
    ChangeKind {
        /// The node changed.
        node: NodeId,
        /// Its new kind.
        kind: NodeKind,
    },
    /// Set or clear a breakpoint on the node.
    ToggleBreakpoint(NodeId),
}

/// Canvas (layout) coordinates to screen coordinates for the last frame drawn.
#[derive(Debug, Clone, Copy)]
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
}

static NEXT_VIEW: AtomicU64 = AtomicU64::new(0);

/// The smallest label the fitted view draws, in physical pixels: fitting never zooms out further.
pub const MIN_LABEL_PX: f32 = 12.0;

/// Space kept around the tree when it is fitted to the view, in canvas units.
const FIT_MARGIN: f32 = 6.0;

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
}

/// The graph editor widget: keeps the egui_graphs view graph, the layout and the selection between frames.
pub struct GraphEditor {
    graph: Graph<Look>,
    view_id: String,
    signature: Option<u64>,
    rects: HashMap<NodeId, Rect>,
    sizes: HashMap<NodeId, Vec2>,
    stacked: HashSet<NodeId>,
    laid_for: Option<Vec2>,
    view_rect: Option<Rect>,
    followed: Option<NodeId>,
    selected: Option<NodeId>,
    fit_pending: bool,
    layout_frozen: bool,
    menu_node: Option<NodeId>,
    press: Option<NodeId>,
    transform: Option<Transform>,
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
            graph: Graph::new(),
            view_id: format!("bt_graph_editor_{n}"),
            signature: None,
            rects: HashMap::new(),
            sizes: HashMap::new(),
            stacked: HashSet::new(),
            laid_for: None,
            view_rect: None,
            followed: None,
            selected: None,
            fit_pending: true,
            layout_frozen: false,
            menu_node: None,
            press: None,
            transform: None,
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

    /// Recentres and zooms the view to show the whole tree, once, on the next frame.
    pub fn fit(&mut self) {
        self.fit_pending = true;
    }

    /// Where node `id` is drawn (when not being dragged), in screen coordinates, as of the last frame.
    pub fn node_rect(&self, id: NodeId) -> Option<Rect> {
        let t = self.transform?;
        self.rects.get(&id).map(|r| t.rect_to_screen(*r))
    }

    /// The graph's canvas on screen (where nodes can be seen), as of the last frame.
    pub fn view_rect(&self) -> Option<Rect> {
        self.view_rect
    }

    /// Every node as drawn in the last frame: screen rectangle and label size (both in points).
    pub fn nodes_on_screen(&self) -> Vec<NodeOnScreen> {
        let Some(t) = self.transform else {
            return Vec::new();
        };
        let mut out: Vec<NodeOnScreen> = self
            .graph
            .nodes_iter()
            .filter_map(|(_, n)| {
                let look = n.payload();
                let r = self.rects.get(&look.id)?;
                Some(NodeOnScreen {
                    id: look.id,
                    label: look.title.clone(),
                    rect: t.rect_to_screen(*r),
                    label_size: look::TITLE_SIZE * t.zoom,
                })
            })
            .collect();
        out.sort_by_key(|n| n.id);
        out
    }

    /// The node drawn at screen position `pos`, as of the last frame.
    pub fn node_at(&self, pos: Pos2) -> Option<NodeId> {
        let t = self.transform?;
        self.node_at_canvas(t.to_canvas(pos))
    }

    fn node_at_canvas(&self, p: Pos2) -> Option<NodeId> {
        self.rects
            .iter()
            .find(|(_, r)| r.contains(p))
            .map(|(id, _)| *id)
    }

    /// Re-measures every node, recomputes the layout and patches the view graph to the tree's nodes and edges.
    fn rebuild(&mut self, ctx: &egui::Context, tree: &Tree) {
        let order = tree.all_preorder();
        let mut looks: HashMap<NodeId, Look> = HashMap::new();
        for &id in &order {
            let mut l = Look::of(id, tree.node(id));
            l.measure(ctx);
            looks.insert(id, l);
        }
        self.sizes = looks.iter().map(|(id, l)| (*id, l.size)).collect();
        self.laid_for = None;

        let existing: HashMap<NodeId, _> = self
            .graph
            .nodes_iter()
            .map(|(i, n)| (n.payload().id, i))
            .collect();
        for (id, idx) in &existing {
            if !looks.contains_key(id) {
                self.graph.remove_node(*idx);
            }
        }
        self.graph.g_mut().clear_edges();
        let mut index = HashMap::new();
        for &id in &order {
            let look = looks[&id].clone();
            let idx = match existing.get(&id) {
                Some(&idx) => {
                    if let Some(n) = self.graph.node_mut(idx) {
                        *n.payload_mut() = look;
                    }
                    idx
                }
                None => self.graph.add_node_custom(look, |n| {
                    n.set_label(String::new());
                    // The box is drawn by this module; egui_graphs' own circle stays tiny and clear.
                    n.set_color(egui::Color32::TRANSPARENT);
                    n.display_mut().radius = 1.0;
                }),
            };
            index.insert(id, idx);
        }
        // Edges are drawn by this module (elbows for stacked children), not by egui_graphs.
        let _ = index;
    }

    /// Lays the tree out for a view of `avail` points: side by side where that fits, children stacked
    /// in indented columns where the tree would otherwise be too wide (see [`fit_layout`]).
    fn relayout(&mut self, tree: &Tree, avail: Vec2) {
        let sizes = &self.sizes;
        let size = |id: NodeId| sizes.get(&id).copied().unwrap_or(Vec2::ZERO);
        let arranged = fit_layout(tree, &size, avail, FIT_MARGIN, 1.0);
        self.rects = arranged.rects;
        self.stacked = arranged.stacked;
        self.laid_for = Some(avail);
    }

    /// The zoom and pan (relative to the widget) that show the whole layout in a widget of `size`.
    ///
    /// The zoom never goes below the one that draws labels [`MIN_LABEL_PX`] physical pixels tall: a
    /// tree too big for that is shown from its top-left corner (pan to see the rest).
    fn fit_transform(&self, size: Vec2, pixels_per_point: f32) -> Option<(f32, Vec2)> {
        let bounds = self.rects.values().copied().reduce(|a, b| a.union(b))?;
        let bounds = bounds.expand(FIT_MARGIN);
        let legible = MIN_LABEL_PX / (look::TITLE_SIZE * pixels_per_point.max(0.1));
        let fit = (size.x / bounds.width()).min(size.y / bounds.height());
        if fit < legible {
            return Some((legible, -bounds.min.to_vec2() * legible));
        }
        let zoom = fit.min(1.25);
        Some((zoom, size / 2.0 - bounds.center().to_vec2() * zoom))
    }

    /// Draws the tree; returns what the user asked for. Never mutates the tree itself.
    pub fn show(&mut self, ui: &mut Ui, view: &GraphInput<'_>) -> Vec<GraphAction> {
        let tree = view.tree;
        let mut actions = Vec::new();

        let sig = signature(tree);
        if self.signature != Some(sig) {
            self.rebuild(ui.ctx(), tree);
            self.signature = Some(sig);
        }
        // On load, on a structural change and when the view is resized: lay out for the view's size.
        let avail = ui.available_size();
        let resized = self
            .laid_for
            .is_some_and(|s| (s - avail).abs().max_elem() > 0.5);
        if self.laid_for.is_none() || resized {
            self.relayout(tree, avail);
        }
        // A structural edit re-lays out without moving the view; a resize refits.
        self.fit_pending |= resized;
        let live = |id: &Option<NodeId>| id.filter(|&n| tree.get(n).is_some());
        self.selected = live(&self.selected);
        self.menu_node = live(&self.menu_node);
        self.press = live(&self.press);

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
        if let (Some(d), Some(t), Some(p), Some(o), true) = (
            self.press,
            self.transform,
            pointer,
            press_origin,
            primary_down,
        ) {
            offset = (p - o) / t.zoom;
            moving = tree.preorder(d).into_iter().collect();
        }
        let drop = match (self.press, self.transform, pointer) {
            (Some(d), Some(t), Some(p)) if primary_down && offset.length() > 4.0 => {
                drop_target(tree, &self.rects, d, t.to_canvas(p))
            }
            _ => None,
        };

        // Live data onto the view graph's nodes.
        let idx_of: Vec<(NodeId, _)> = self
            .graph
            .nodes_iter()
            .map(|(i, n)| (n.payload().id, i))
            .collect();
        for (id, idx) in idx_of {
            let Some(n) = self.graph.node_mut(idx) else {
                continue;
            };
            let look = n.payload_mut();
            look.fill = state_color((view.states)(id));
            look.changed = view.changed.contains(&id);
            look.breakpoint = view.breakpoints.contains(&id);
            look.finding = view.findings.contains_key(&id);
            look.selected = self.selected == Some(id);
            look.drop_target = drop.is_some_and(|(p, _)| p == id);
            let shift = if moving.contains(&id) {
                offset
            } else {
                Vec2::ZERO
            };
            if let Some(r) = self.rects.get(&id) {
                n.set_location(r.center() + shift);
            }
            // Marking the pressed node "dragged" keeps egui_graphs from panning while a node is dragged.
            n.set_dragged(self.press == Some(id));
        }

        if !self.layout_frozen {
            // egui_graphs' random layout runs once unless its state says it already ran: say so, so
            // it never moves our nodes. Its state type is opaque apart from serde.
            let state =
                serde_json::from_value::<LayoutStateRandom>(serde_json::json!({"triggered": true}));
            debug_assert!(
                state.is_ok(),
                "egui_graphs' random layout state no longer has `triggered`"
            );
            if let Ok(state) = state {
                egui_graphs::set_layout_state(ui, state, Some(self.view_id.clone()));
            }
            self.layout_frozen = true;
        }

        let interaction = SettingsInteraction::new()
            .with_dragging_enabled(false)
            .with_hover_enabled(false)
            .with_node_clicking_enabled(false);
        let navigation = SettingsNavigation::new()
            .with_fit_to_screen_enabled(false)
            .with_zoom_and_pan_enabled(true);
        let style = SettingsStyle::new().with_edge_stroke_hook(|_, _, s, _| {
            Stroke::new(s.width, egui::Color32::from_gray(130))
        });
        let resp = GraphView::<LayoutStateRandom, LayoutRandom>::new()
            .with_interactions(&interaction)
            .with_navigations(&navigation)
            .with_styles(&style)
            .with_id(Some(self.view_id.clone()))
            .show(ui, &mut self.graph)
            .response;

        let meta = MetadataFrame::new(Some(self.view_id.clone())).load(ui);
        let t = Transform {
            origin: resp.rect.min,
            zoom: meta.zoom,
            pan: meta.pan,
        };
        self.transform = Some(t);
        self.view_rect = Some(resp.rect);

        // Node boxes over the edges; the dragged subtree last, on top.
        let painter = ui.painter_at(resp.rect);
        let shifted = |id: NodeId| {
            let shift = if moving.contains(&id) {
                offset
            } else {
                Vec2::ZERO
            };
            self.rects
                .get(&id)
                .map(|r| t.rect_to_screen(r.translate(shift)))
        };
        let edge = Stroke::new(1.5 * t.zoom.max(0.5), egui::Color32::from_gray(130));
        for id in tree.all_preorder() {
            let Some(p) = shifted(id) else {
                continue;
            };
            for &c in tree.children(id) {
                let Some(k) = shifted(c) else {
                    continue;
                };
                if self.stacked.contains(&id) {
                    let x = p.left() + layout::INDENT * t.zoom / 2.0;
                    painter
                        .line_segment([Pos2::new(x, p.bottom()), Pos2::new(x, k.center().y)], edge);
                    painter.line_segment(
                        [
                            Pos2::new(x, k.center().y),
                            Pos2::new(k.left(), k.center().y),
                        ],
                        edge,
                    );
                } else {
                    painter.line_segment([p.center_bottom(), k.center_top()], edge);
                }
            }
        }
        let order = tree.all_preorder();
        let (fixed, dragged): (Vec<NodeId>, Vec<NodeId>) =
            order.iter().copied().partition(|id| !moving.contains(id));
        let looks: HashMap<NodeId, &Look> = self
            .graph
            .nodes_iter()
            .map(|(_, n)| (n.payload().id, n.payload()))
            .collect();
        for id in fixed.into_iter().chain(dragged) {
            let (Some(look), Some(r)) = (looks.get(&id), self.rects.get(&id)) else {
                continue;
            };
            let shift = if moving.contains(&id) {
                offset
            } else {
                Vec2::ZERO
            };
            let rect = t.rect_to_screen(r.translate(shift));
            if rect.intersects(resp.rect) {
                painter.extend(look.shapes(ui.ctx(), rect, t.zoom));
            }
        }
        if let Some((parent, index)) = drop {
            self.paint_insertion(&painter, tree, t, parent, index);
        }

        // Pointer input, hit-tested against the layout.
        let hovered = resp.hover_pos().and_then(|p| self.node_at(p));
        if self.press.is_some() {
            ui.ctx().set_cursor_icon(CursorIcon::Grabbing);
        } else if hovered.is_some() {
            ui.ctx().set_cursor_icon(CursorIcon::PointingHand);
        }
        if self.press.is_none() && resp.is_pointer_button_down_on() && primary_down {
            self.press = press_origin.and_then(|p| self.node_at(p));
        }
        if resp.clicked() {
            self.selected = resp.interact_pointer_pos().and_then(|p| self.node_at(p));
            actions.extend(self.selected.map(GraphAction::Select));
        }
        if resp.secondary_clicked() {
            self.menu_node = resp.interact_pointer_pos().and_then(|p| self.node_at(p));
            if let Some(n) = self.menu_node {
                self.selected = Some(n);
                actions.push(GraphAction::Select(n));
            }
        }
        if resp.drag_stopped_by(PointerButton::Primary) {
            if let (Some(d), Some(p)) = (self.press, resp.interact_pointer_pos().or(pointer)) {
                if let Some((parent, index)) = drop_target(tree, &self.rects, d, t.to_canvas(p)) {
                    actions.push(GraphAction::Move {
                        node: d,
                        parent,
                        index,
                    });
                }
            }
        }
        if !primary_down {
            self.press = None;
        }

        let menu_node = self.menu_node;
        let mut fit_now = false;
        resp.context_menu(|ui| match menu_node {
            Some(n) => edit::node_menu(
                ui,
                tree,
                n,
                view.names,
                view.breakpoints.contains(&n),
                &mut actions,
            ),
            None => {
                if ui.button("Fit to view").clicked() {
                    fit_now = true;
                    ui.close();
                }
            }
        });
        if let Some(text) = hovered.and_then(|n| view.findings.get(&n)) {
            let label = hovered
                .map(|n| tree.node(n).kind.label())
                .unwrap_or_default();
            resp.clone().on_hover_ui_at_pointer(|ui| {
                ui.strong(label);
                ui.label(text);
            });
        }

        // View changes take effect from the next frame.
        let mut meta = meta;
        let mut view_changed = false;
        if fit_now || self.fit_pending {
            if let Some((zoom, pan)) =
                self.fit_transform(resp.rect.size(), ui.ctx().pixels_per_point())
            {
                meta.zoom = zoom;
                meta.pan = pan;
                view_changed = true;
            }
            self.fit_pending = false;
        }
        // Follow the run: when the running node changes and is out of view, bring it to the centre
        // (once per change, so panning away while it runs is not undone).
        let running = tree
            .all_preorder()
            .into_iter()
            .filter(|&n| (view.states)(n) == Some(State::Running))
            .last();
        if running != self.followed && self.press.is_none() {
            self.followed = running;
            if let Some(r) = running.and_then(|n| self.rects.get(&n)) {
                let on_screen = Transform {
                    origin: resp.rect.min,
                    zoom: meta.zoom,
                    pan: meta.pan,
                }
                .rect_to_screen(*r);
                if !resp.rect.contains_rect(on_screen) {
                    meta.pan += resp.rect.center() - on_screen.center();
                    view_changed = true;
                }
            }
        }
        if resp.hovered() {
            let (scroll, zooming) = ui.input(|i| {
                (
                    i.smooth_scroll_delta,
                    i.modifiers.command || i.zoom_delta() != 1.0,
                )
            });
            if scroll != Vec2::ZERO && !zooming {
                meta.pan += scroll;
                view_changed = true;
            }
        }
        if view_changed {
            self.transform = Some(Transform {
                origin: resp.rect.min,
                zoom: meta.zoom,
                pan: meta.pan,
            });
            meta.save(ui);
        }
        actions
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
        let kids: Vec<Rect> = tree
            .children(parent)
            .iter()
            .filter_map(|c| self.rects.get(c).copied())
            .collect();
        let Some(pr) = self.rects.get(&parent) else {
            return;
        };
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
        painter.line_segment(
            [
                t.to_screen(Pos2::new(x, top)),
                t.to_screen(Pos2::new(x, bottom)),
            ],
            Stroke::new(3.0, egui::Color32::from_rgb(80, 170, 255)),
        );
    }
}
