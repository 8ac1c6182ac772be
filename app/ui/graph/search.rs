//! The graph's search bar (Ctrl+F): which nodes match, the current match, and the bar itself.

use crate::tree::NodeId;
use egui::{Align2, Context, Id, Key, Order, Rect, TextEdit, Vec2};

/// What the search bar asked for this frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Ask {
    /// Go to the next match (Enter, F3, ">").
    Next,
    /// Go to the previous match (Shift+Enter, Shift+F3, "<").
    Prev,
    /// Close the bar (Escape, "x").
    Close,
}

/// The search's state: open or not, the query, its matches in tree order and the current one.
#[derive(Debug, Default)]
pub(super) struct Search {
    /// The bar is shown.
    pub open: bool,
    /// What is typed.
    pub query: String,
    /// The nodes matching `query`, in tree order.
    pub matches: Vec<NodeId>,
    /// Index into `matches` of the node last jumped to.
    pub current: Option<usize>,
    /// Give the text field the keyboard focus on the next frame.
    pub focus: bool,
    /// The query and tree revision `matches` were computed for.
    computed: Option<(String, u64)>,
}

impl Search {
    /// Recomputes the matches when the query or the tree (`rev`) changed: nodes whose search text
    /// (lower-case) contains the query, case-insensitively. An empty query matches nothing.
    pub fn update(&mut self, rev: u64, haystack: &[(NodeId, String)]) {
        let key = (self.query.clone(), rev);
        if self.computed.as_ref() == Some(&key) {
            return;
        }
        let q = self.query.trim().to_lowercase();
        let before = self.current.and_then(|i| self.matches.get(i).copied());
        self.matches = if q.is_empty() {
            Vec::new()
        } else {
            haystack
                .iter()
                .filter(|(_, h)| h.contains(&q))
                .map(|(id, _)| *id)
                .collect()
        };
        // The current match stays current while it still matches.
        self.current = before.and_then(|b| self.matches.iter().position(|&m| m == b));
        self.computed = Some(key);
    }

    /// Closes the bar: no matches, no current match (the query stays for the next Ctrl+F).
    pub fn close(&mut self) {
        self.open = false;
        self.focus = false;
        self.matches.clear();
        self.current = None;
        self.computed = None;
    }

    /// Moves to the next (or previous) match, wrapping around; returns the node to jump to.
    pub fn step(&mut self, forward: bool) -> Option<NodeId> {
        let n = self.matches.len();
        if n == 0 {
            return None;
        }
        let i = match (self.current, forward) {
            (None, true) => 0,
            (None, false) => n - 1,
            (Some(i), true) => (i + 1) % n,
            (Some(i), false) => (i + n - 1) % n,
        };
        self.current = Some(i);
        self.matches.get(i).copied()
    }

    /// "k of n": the current match's number (0 before the first jump) and how many there are.
    pub fn counter(&self) -> String {
        format!(
            "{} of {}",
            self.current.map_or(0, |i| i + 1),
            self.matches.len()
        )
    }
}

/// The id of the bar's text field (to ask whether it has the focus).
pub(super) fn field_id(editor: Id) -> Id {
    editor.with("search_field")
}

/// Draws the bar at the top right of the graph canvas `canvas` in its own layer, above the graph;
/// returns what it asked for.
pub(super) fn bar(ctx: &Context, editor: Id, canvas: Rect, s: &mut Search) -> Option<Ask> {
    let mut ask = None;
    let field = field_id(editor);
    egui::Area::new(editor.with("search_bar"))
        .order(Order::Foreground)
        .pivot(Align2::RIGHT_TOP)
        .fixed_pos(canvas.right_top() + Vec2::new(-8.0, 8.0))
        .constrain_to(canvas)
        .show(ctx, |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.horizontal(|ui| {
                    let te = ui.add(
                        TextEdit::singleline(&mut s.query)
                            .id(field)
                            .hint_text("Find node")
                            .desired_width(110.0),
                    );
                    if s.focus {
                        te.request_focus();
                        s.focus = false;
                    }
                    if te.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter)) {
                        let back = ui.input(|i| i.modifiers.shift);
                        ask = Some(if back { Ask::Prev } else { Ask::Next });
                        // Enter leaves a single-line field: keep typing in it.
                        s.focus = true;
                    }
                    ui.label(s.counter());
                    if ui
                        .small_button("<")
                        .on_hover_text("Previous (Shift+Enter)")
                        .clicked()
                    {
                        ask = Some(Ask::Prev);
                    }
                    if ui
                        .small_button(">")
                        .on_hover_text("Next (Enter, F3)")
                        .clicked()
                    {
                        ask = Some(Ask::Next);
                    }
                    if ui
                        .small_button("x")
                        .on_hover_text("Close (Escape)")
                        .clicked()
                    {
                        ask = Some(Ask::Close);
                    }
                });
            });
        });
    ask
}
