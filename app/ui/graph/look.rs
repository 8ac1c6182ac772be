//! How one node looks: its text, size, colours and marks, and the shapes that draw it.

use crate::exec::State;
use crate::tree::{Attributes, Call, Family, Node, NodeId, NodeKind};
use egui::epaint::{CircleShape, RectShape, TextShape};
use egui::text::{LayoutJob, TextFormat, TextWrapping};
use egui::{Color32, Context, FontId, Galley, Pos2, Rect, Shape, Stroke, StrokeKind, Vec2};
use std::sync::Arc;

/// Fill of a node that is not running (no state, or `Ready`).
pub const IDLE: Color32 = Color32::from_rgb(222, 225, 230);
/// Fill of a running node.
pub const RUNNING: Color32 = Color32::from_rgb(255, 193, 7);
/// Fill of a node that succeeded.
pub const SUCCEEDED: Color32 = Color32::from_rgb(102, 187, 106);
/// Fill of a node that failed.
pub const FAILED: Color32 = Color32::from_rgb(239, 83, 80);

/// The fill colour for a node's live state: idle grey, running amber, succeeded green, failed red.
pub fn state_color(state: Option<State>) -> Color32 {
    match state {
        None | Some(State::Ready) => IDLE,
        Some(State::Running) => RUNNING,
        Some(State::Succeeded) => SUCCEEDED,
        Some(State::Failed) => FAILED,
    }
}

const TEXT: Color32 = Color32::from_gray(20);
const SELECTED: Color32 = Color32::from_rgb(30, 110, 240);
const DROP: Color32 = Color32::from_rgb(80, 170, 255);
const CHANGED: Color32 = Color32::from_rgb(220, 20, 20);
const BREAKPOINT: Color32 = Color32::from_rgb(200, 20, 30);
const WARNING: Color32 = Color32::from_rgb(255, 152, 0);
/// Outline of a node that matches the search.
pub const MATCH: Color32 = Color32::from_rgb(170, 40, 200);
const BADGE: Color32 = Color32::from_rgb(55, 65, 90);

/// Font size of a node's first line at zoom 1, in points.
pub(super) const TITLE_SIZE: f32 = 14.0;
const DETAIL_SIZE: f32 = 11.5;
const ATTR_SIZE: f32 = 10.5;
const BADGE_SIZE: f32 = 10.5;
const PAD: Vec2 = Vec2::new(7.0, 3.0);
const LINE_GAP: f32 = 2.0;
/// Space between the call name and its arguments on the first line.
const WORD_GAP: f32 = 6.0;
const MIN_WIDTH: f32 = 40.0;
/// The widest a node's box gets at zoom 1; longer text is elided with "…" (the full text shows on hover).
pub const MAX_WIDTH: f32 = 180.0;
/// Room for the collapse toggle at the left of a node that has children.
const TOGGLE_W: f32 = 12.0;

/// The family of outline a node is drawn with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outline {
    /// A root: heavy double border.
    Root,
    /// Composites and decorators: rounded box with the keyword (and count).
    Branch,
    /// Actions: square-cornered box, call name bold, arguments after it.
    Action,
    /// Conditions: a pill.
    Condition,
    /// Wait and branch leaves: square-cornered box with the label.
    Leaf,
}

/// Everything needed to draw one node.
#[derive(Debug, Clone)]
pub struct Look {
    /// The tree node drawn.
    pub id: NodeId,
    /// Which outline to draw.
    pub outline: Outline,
    /// The label: keyword and count, or the call name.
    pub title: String,
    /// The call arguments, if any, drawn after the title on the same line.
    pub detail: Option<String>,
    /// Second line: guards and callbacks, if any.
    pub attrs: Option<String>,
    /// Size in canvas units (points at zoom 1).
    pub size: Vec2,
    /// Whether the text is longer than the box (elided with "…").
    pub elided: bool,
    /// Fill colour (from the live state).
    pub fill: Color32,
    /// Changed since the last version: red dashed outline.
    pub changed: bool,
    /// Has a breakpoint: red dot.
    pub breakpoint: bool,
    /// Has a verifier finding: warning triangle.
    pub finding: bool,
    /// Selected in the editor.
    pub selected: bool,
    /// Would receive the node being dragged.
    pub drop_target: bool,
    /// Has children: draws the collapse toggle.
    pub branch: bool,
    /// Its subtree is folded: the toggle points right and a badge counts the hidden nodes.
    pub collapsed: bool,
    /// How many nodes its subtree has below it (shown in the badge when collapsed).
    pub hidden: usize,
    /// Matches the search: outlined.
    pub matched: bool,
    /// The search's current match: outlined heavier.
    pub current: bool,
}

fn call_text(c: &Call) -> String {
    if c.args.is_empty() {
        c.name.clone()
    } else {
        let args: Vec<String> = c.args.iter().map(|a| a.to_string()).collect();
        format!("{}({})", c.name, args.join(", "))
    }
}

fn attrs_text(a: &Attributes) -> Option<String> {
    let mut parts = Vec::new();
    if let Some(g) = &a.while_ {
        parts.push(format!("while {}", call_text(&g.call)));
    }
    if let Some(g) = &a.until {
        parts.push(format!("until {}", call_text(&g.call)));
    }
    for (k, c) in [("entry", &a.entry), ("step", &a.step), ("exit", &a.exit)] {
        if let Some(c) = c {
            parts.push(format!("{k} {}", call_text(c)));
        }
    }
    (!parts.is_empty()).then(|| parts.join("  "))
}

/// One line of text, elided with "…" to `max_width` points when longer.
fn line(
    f: &mut egui::epaint::text::FontsView<'_>,
    text: &str,
    font: FontId,
    color: Color32,
    max_width: f32,
) -> Arc<Galley> {
    let mut job = LayoutJob::single_section(text.to_string(), TextFormat::simple(font, color));
    job.wrap = TextWrapping {
        max_width: max_width.max(1.0),
        max_rows: 1,
        break_anywhere: true,
        overflow_character: Some('…'),
    };
    f.layout_job(job)
}

/// The galleys of one node at some zoom: the first line's title and arguments, then the attributes.
struct Lines {
    title: Arc<Galley>,
    detail: Option<Arc<Galley>>,
    attrs: Option<Arc<Galley>>,
}

impl Look {
    /// The look of `node` without live data (idle fill, no marks); `size` is left zero for [`Look::measure`].
    pub fn of(id: NodeId, node: &Node) -> Look {
        let (outline, title, detail) = match &node.kind {
            NodeKind::Root { .. } => (Outline::Root, node.kind.label(), None),
            NodeKind::Action(c) => (Outline::Action, c.name.clone(), args_text(c)),
            NodeKind::Condition(c) => (Outline::Condition, c.name.clone(), args_text(c)),
            NodeKind::Lotto { weights: Some(w) } => {
                let w: Vec<String> = w.iter().map(|x| x.to_string()).collect();
                (Outline::Branch, format!("lotto [{}]", w.join(", ")), None)
            }
            k if k.family() == Family::Leaf => (Outline::Leaf, k.label(), None),
            k => (Outline::Branch, k.label(), None),
        };
        Look {
            id,
            outline,
            title,
            detail,
            attrs: attrs_text(&node.attrs),
            size: Vec2::ZERO,
            elided: false,
            fill: IDLE,
            changed: false,
            breakpoint: false,
            finding: false,
            selected: false,
            drop_target: false,
            branch: !node.children.is_empty(),
            collapsed: false,
            hidden: 0,
            matched: false,
            current: false,
        }
    }

    /// The whole text of the node, unelided: what the hover tooltip shows.
    pub fn full_text(&self) -> String {
        let mut s = self.title.clone();
        if let Some(d) = &self.detail {
            s.push(' ');
            s.push_str(d);
        }
        if let Some(a) = &self.attrs {
            s.push('\n');
            s.push_str(a);
        }
        s
    }

    /// The text the search looks in, lower-cased: keyword, label, name, arguments and attributes.
    pub fn search_text(&self, node: &Node) -> String {
        format!(
            "{} {} {} {}",
            node.kind.keyword(),
            self.title,
            self.detail.as_deref().unwrap_or(""),
            self.attrs.as_deref().unwrap_or("")
        )
        .to_lowercase()
    }

    fn badge_text(&self) -> Option<String> {
        (self.collapsed && self.hidden > 0).then(|| format!("+{}", self.hidden))
    }

    /// Left and right padding inside the box, in canvas units: room for the toggle and the badge.
    fn pads(&self, ctx: &Context) -> (f32, f32) {
        let left = PAD.x + if self.branch { TOGGLE_W } else { 0.0 };
        let badge = self.badge_text().map_or(0.0, |b| {
            let g = ctx.fonts_mut(|f| {
                f.layout_no_wrap(b, FontId::proportional(BADGE_SIZE), Color32::WHITE)
            });
            g.size().x + 10.0
        });
        let mut right = PAD.x + badge;
        if self.outline == Outline::Condition {
            right += 6.0;
        }
        (left, right)
    }

    /// Sets `size` (and `elided`) from the text measured with the context's fonts at zoom 1; a box is
    /// never wider than [`MAX_WIDTH`].
    pub fn measure(&mut self, ctx: &Context) {
        let (left, right) = self.pads(ctx);
        let natural = self.lines(ctx, 1.0, f32::INFINITY);
        let mut content = natural.title.size().x;
        let mut line_h = natural.title.size().y;
        if let Some(d) = &natural.detail {
            content += WORD_GAP + d.size().x;
            line_h = line_h.max(d.size().y);
        }
        let mut h = line_h;
        if let Some(a) = &natural.attrs {
            content = content.max(a.size().x);
            h += LINE_GAP + a.size().y;
        }
        let mut extra = Vec2::new(left + right, PAD.y * 2.0);
        if self.outline == Outline::Condition {
            extra.x += 6.0; // the rounded ends, both sides
        }
        if self.outline == Outline::Root {
            extra += Vec2::splat(4.0);
        }
        let natural_w = content + extra.x;
        self.elided = natural_w > MAX_WIDTH;
        let w = natural_w.clamp(MIN_WIDTH, MAX_WIDTH);
        self.size = Vec2::new(w.ceil(), (h + extra.y).ceil());
    }

    /// The lines laid out at `zoom`, elided to `text_w` points of the first line (`INFINITY`: natural).
    fn lines(&self, ctx: &Context, zoom: f32, text_w: f32) -> Lines {
        let z = |s: f32| (s * zoom).max(1.0);
        ctx.fonts_mut(|f| {
            let title = line(
                f,
                &self.title,
                FontId::proportional(z(TITLE_SIZE)),
                TEXT,
                text_w,
            );
            let rest = text_w - title.size().x - WORD_GAP * zoom;
            let detail = self
                .detail
                .as_ref()
                .filter(|_| rest > 12.0 * zoom)
                .map(|d| line(f, d, FontId::monospace(z(DETAIL_SIZE)), TEXT, rest));
            let attrs = self.attrs.as_ref().map(|a| {
                line(
                    f,
                    a,
                    FontId::proportional(z(ATTR_SIZE)),
                    Color32::from_gray(60),
                    text_w,
                )
            });
            Lines {
                title,
                detail,
                attrs,
            }
        })
    }

    fn bold_title(&self) -> bool {
        matches!(self.outline, Outline::Root | Outline::Action)
    }

    /// Where the collapse toggle of a node drawn in `rect` (screen) at `zoom` is: its left strip.
    pub fn toggle_rect(rect: Rect, zoom: f32) -> Rect {
        Rect::from_min_max(
            rect.min,
            Pos2::new(
                (rect.left() + (PAD.x + TOGGLE_W) * zoom).min(rect.right()),
                rect.bottom(),
            ),
        )
    }

    /// The shapes that draw this node into `rect` (screen coordinates) at `zoom`.
    pub fn shapes(&self, ctx: &Context, rect: Rect, zoom: f32) -> Vec<Shape> {
        let mut out = Vec::new();
        let radius = match self.outline {
            Outline::Root => 3.0 * zoom,
            Outline::Branch => 8.0 * zoom,
            Outline::Action | Outline::Leaf => 2.0 * zoom,
            Outline::Condition => rect.height() / 2.0,
        }
        .min(255.0);
        let border = match self.outline {
            Outline::Root => Stroke::new(3.0 * zoom, Color32::from_rgb(35, 45, 70)),
            Outline::Branch => Stroke::new(1.5 * zoom, Color32::from_gray(70)),
            _ => Stroke::new(1.0 * zoom, Color32::from_gray(90)),
        };

        if self.drop_target {
            out.push(
                RectShape::stroke(
                    rect.expand(7.0 * zoom),
                    radius,
                    Stroke::new(3.0 * zoom, DROP),
                    StrokeKind::Outside,
                )
                .into(),
            );
        }
        if self.matched {
            let w = if self.current { 3.5 } else { 2.0 };
            out.push(
                RectShape::stroke(
                    rect.expand(4.0 * zoom),
                    radius + 4.0 * zoom,
                    Stroke::new(w * zoom.max(0.5), MATCH),
                    StrokeKind::Outside,
                )
                .into(),
            );
        }
        if self.changed {
            let r = rect.expand(5.0 * zoom);
            let path = [
                r.left_top(),
                r.right_top(),
                r.right_bottom(),
                r.left_bottom(),
                r.left_top(),
            ];
            out.extend(Shape::dashed_line(
                &path,
                Stroke::new(1.8 * zoom, CHANGED),
                6.0 * zoom,
                4.0 * zoom,
            ));
        }
        if self.collapsed {
            // A second box peeking out below: the folded subtree.
            out.push(
                RectShape::new(
                    rect.translate(Vec2::new(3.0, 3.0) * zoom),
                    radius,
                    self.fill.gamma_multiply(0.8),
                    border,
                    StrokeKind::Inside,
                )
                .into(),
            );
        }
        out.push(RectShape::new(rect, radius, self.fill, border, StrokeKind::Inside).into());
        if self.outline == Outline::Root {
            out.push(
                RectShape::stroke(
                    rect.shrink(4.5 * zoom),
                    radius,
                    Stroke::new(1.0 * zoom, Color32::from_rgb(35, 45, 70)),
                    StrokeKind::Inside,
                )
                .into(),
            );
        }
        if self.selected {
            out.push(
                RectShape::stroke(
                    rect.expand(2.5 * zoom),
                    radius + 2.5 * zoom,
                    Stroke::new(2.5 * zoom, SELECTED),
                    StrokeKind::Outside,
                )
                .into(),
            );
        }

        // Text: the first line (title, then arguments) and the attributes, centred in the room left
        // between the toggle and the badge.
        let (left, right) = self.pads(ctx);
        let mut extra = 0.0;
        if self.outline == Outline::Condition {
            extra += 3.0;
        }
        if self.outline == Outline::Root {
            extra += 2.0;
        }
        let inner = Rect::from_min_max(
            Pos2::new(rect.left() + (left + extra) * zoom, rect.top()),
            Pos2::new(rect.right() - (right + extra) * zoom, rect.bottom()),
        );
        let lines = self.lines(ctx, zoom, inner.width());
        let line_h = lines
            .title
            .size()
            .y
            .max(lines.detail.as_ref().map_or(0.0, |d| d.size().y));
        let total = line_h
            + lines
                .attrs
                .as_ref()
                .map_or(0.0, |a| a.size().y + LINE_GAP * zoom);
        let ppp = ctx.pixels_per_point();
        let snap = |v: f32| (v * ppp).round() / ppp;
        let top = rect.center().y - total / 2.0;
        let first_w = lines.title.size().x
            + lines
                .detail
                .as_ref()
                .map_or(0.0, |d| WORD_GAP * zoom + d.size().x);
        let mut x = inner.center().x - first_w / 2.0;
        let title_pos = Pos2::new(snap(x), snap(top + (line_h - lines.title.size().y) / 2.0));
        if self.bold_title() {
            // The default fonts have no bold face: draw the title twice, a whole pixel apart
            // (both copies start on the pixel grid, so rounding cannot merge them).
            let dx = (0.7 * zoom * ppp).round().max(1.0) / ppp;
            out.push(
                TextShape::new(title_pos + Vec2::new(dx, 0.0), lines.title.clone(), TEXT).into(),
            );
        }
        x += lines.title.size().x + WORD_GAP * zoom;
        out.push(TextShape::new(title_pos, lines.title, TEXT).into());
        if let Some(d) = lines.detail {
            let p = Pos2::new(snap(x), snap(top + (line_h - d.size().y) / 2.0));
            out.push(TextShape::new(p, d, TEXT).into());
        }
        if let Some(a) = lines.attrs {
            let p = Pos2::new(
                snap(inner.center().x - a.size().x / 2.0),
                snap(top + line_h + LINE_GAP * zoom),
            );
            out.push(TextShape::new(p, a, TEXT).into());
        }

        if self.branch {
            // The toggle: ▾ open, ▸ folded.
            let t = Self::toggle_rect(rect, zoom);
            let c = Pos2::new(
                t.left() + (PAD.x + TOGGLE_W * 0.45) * zoom,
                rect.top() + (PAD.y + line_h / zoom / 2.0) * zoom,
            );
            let s = 4.0 * zoom;
            let pts = if self.collapsed {
                vec![
                    c + Vec2::new(-s * 0.6, -s),
                    c + Vec2::new(s * 0.9, 0.0),
                    c + Vec2::new(-s * 0.6, s),
                ]
            } else {
                vec![
                    c + Vec2::new(-s, -s * 0.6),
                    c + Vec2::new(s, -s * 0.6),
                    c + Vec2::new(0.0, s * 0.9),
                ]
            };
            out.push(Shape::convex_polygon(
                pts,
                Color32::from_gray(50),
                Stroke::NONE,
            ));
        }
        if let Some(b) = self.badge_text() {
            let g = ctx.fonts_mut(|f| {
                f.layout_no_wrap(
                    b,
                    FontId::proportional((BADGE_SIZE * zoom).max(1.0)),
                    Color32::WHITE,
                )
            });
            let h = g.size().y + 2.0 * zoom;
            let w = g.size().x + 8.0 * zoom;
            let r = Rect::from_min_size(
                Pos2::new(
                    rect.right() - (PAD.x + extra - 2.0) * zoom - w,
                    rect.top() + (PAD.y + line_h / zoom / 2.0) * zoom - h / 2.0,
                ),
                Vec2::new(w, h),
            );
            out.push(RectShape::filled(r, h / 2.0, BADGE).into());
            out.push(TextShape::new(r.center() - g.size() / 2.0, g, Color32::WHITE).into());
        }

        if self.breakpoint {
            out.push(
                CircleShape {
                    center: rect.left_top() + Vec2::new(1.0, 1.0) * zoom,
                    radius: 5.5 * zoom,
                    fill: BREAKPOINT,
                    stroke: Stroke::new(1.2 * zoom, Color32::WHITE),
                }
                .into(),
            );
        }
        if self.finding {
            let c = rect.right_top();
            let pts = vec![
                c + Vec2::new(0.0, -8.0) * zoom,
                c + Vec2::new(8.0, 6.0) * zoom,
                c + Vec2::new(-8.0, 6.0) * zoom,
            ];
            out.push(Shape::convex_polygon(
                pts,
                WARNING,
                Stroke::new(1.0 * zoom, Color32::from_rgb(90, 50, 0)),
            ));
            let bang = ctx.fonts_mut(|f| {
                f.layout_no_wrap(
                    "!".into(),
                    FontId::proportional((10.0 * zoom).max(1.0)),
                    Color32::BLACK,
                )
            });
            let p = c + Vec2::new(0.0, 1.5) * zoom - bang.size() / 2.0;
            out.push(TextShape::new(p, bang, Color32::BLACK).into());
        }
        out
    }
}

fn args_text(c: &Call) -> Option<String> {
    if c.args.is_empty() {
        None
    } else {
        let args: Vec<String> = c.args.iter().map(|a| a.to_string()).collect();
        Some(args.join(", "))
    }
}
