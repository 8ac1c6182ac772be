//! How one node looks: its text, size, colours and marks, and the shapes that draw it.

use crate::exec::State;
use crate::tree::{Attributes, Call, Family, Node, NodeId, NodeKind};
use egui::epaint::{CircleShape, RectShape, TextShape};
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

/// Font size of a node's first line at zoom 1, in points.
pub(super) const TITLE_SIZE: f32 = 14.0;
const DETAIL_SIZE: f32 = 11.5;
const ATTR_SIZE: f32 = 10.5;
const PAD: Vec2 = Vec2::new(9.0, 4.0);
const LINE_GAP: f32 = 2.0;
const MIN_WIDTH: f32 = 56.0;

/// The family of outline a node is drawn with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outline {
    /// A root: heavy double border.
    Root,
    /// Composites and decorators: rounded box with the keyword (and count).
    Branch,
    /// Actions: square-cornered box, call name bold, arguments below.
    Action,
    /// Conditions: a pill.
    Condition,
    /// Wait and branch leaves: square-cornered box with the label.
    Leaf,
}

/// Everything needed to draw one node; kept as the payload of its egui_graphs node.
#[derive(Debug, Clone)]
pub struct Look {
    /// The tree node drawn.
    pub id: NodeId,
    /// Which outline to draw.
    pub outline: Outline,
    /// First line: keyword and count, or the call name.
    pub title: String,
    /// Second line: call arguments, if any.
    pub detail: Option<String>,
    /// Last line: guards and callbacks, if any.
    pub attrs: Option<String>,
    /// Size in canvas units (points at zoom 1).
    pub size: Vec2,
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
            fill: IDLE,
            changed: false,
            breakpoint: false,
            finding: false,
            selected: false,
            drop_target: false,
        }
    }

    /// Sets `size` from the text measured with the context's fonts at zoom 1.
    pub fn measure(&mut self, ctx: &Context) {
        let g = self.galleys(ctx, 1.0);
        let mut w: f32 = 0.0;
        let mut h = 0.0;
        for (i, gal) in g.iter().enumerate() {
            w = w.max(gal.size().x);
            h += gal.size().y + if i > 0 { LINE_GAP } else { 0.0 };
        }
        let mut size = Vec2::new(w, h) + PAD * 2.0;
        if self.outline == Outline::Condition {
            size.x += size.y * 0.5; // room for the rounded ends
        }
        if self.outline == Outline::Root {
            size += Vec2::splat(4.0);
        }
        size.x = size.x.max(MIN_WIDTH);
        self.size = Vec2::new(size.x.ceil(), size.y.ceil());
    }

    fn galleys(&self, ctx: &Context, zoom: f32) -> Vec<Arc<Galley>> {
        let z = |s: f32| (s * zoom).max(1.0);
        ctx.fonts_mut(|f| {
            let mut out = vec![f.layout_no_wrap(
                self.title.clone(),
                FontId::proportional(z(TITLE_SIZE)),
                TEXT,
            )];
            if let Some(d) = &self.detail {
                out.push(f.layout_no_wrap(d.clone(), FontId::monospace(z(DETAIL_SIZE)), TEXT));
            }
            if let Some(a) = &self.attrs {
                out.push(f.layout_no_wrap(
                    a.clone(),
                    FontId::proportional(z(ATTR_SIZE)),
                    Color32::from_gray(60),
                ));
            }
            out
        })
    }

    fn bold_title(&self) -> bool {
        matches!(self.outline, Outline::Root | Outline::Action)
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

        // Text lines, centred.
        let galleys = self.galleys(ctx, zoom);
        let total: f32 = galleys.iter().map(|g| g.size().y).sum::<f32>()
            + LINE_GAP * zoom * galleys.len().saturating_sub(1) as f32;
        let ppp = ctx.pixels_per_point();
        let snap = |v: f32| (v * ppp).round() / ppp;
        let mut y = rect.center().y - total / 2.0;
        for (i, g) in galleys.into_iter().enumerate() {
            let pos = Pos2::new(snap(rect.center().x - g.size().x / 2.0), snap(y));
            y += g.size().y + LINE_GAP * zoom;
            if i == 0 && self.bold_title() {
                // The default fonts have no bold face: draw the title twice, a whole pixel apart
                // (both copies start on the pixel grid, so rounding cannot merge them).
                let dx = (0.7 * zoom * ppp).round().max(1.0) / ppp;
                out.push(TextShape::new(pos + Vec2::new(dx, 0.0), g.clone(), TEXT).into());
            }
            out.push(TextShape::new(pos, g, TEXT).into());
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
        Some(wrap_words(&args.join(", "), DETAIL_LINE))
    }
}

/// Longest line of call arguments, in characters (the font is monospaced), before it wraps.
const DETAIL_LINE: usize = 48;

/// Breaks `text` into lines of at most `max` characters at spaces (a longer word keeps its own line),
/// so long arguments make a taller box instead of a very wide one.
fn wrap_words(text: &str, max: usize) -> String {
    let mut out = String::new();
    let mut line = 0usize;
    for word in text.split(' ') {
        let n = word.chars().count();
        if line > 0 && line + 1 + n > max {
            out.push('\n');
            line = 0;
        } else if line > 0 {
            out.push(' ');
            line += 1;
        }
        out.push_str(word);
        line += n;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::wrap_words;

    #[test]
    fn long_arguments_wrap_at_spaces() {
        let w = wrap_words("\"there are no cups on the table\", \"table_area\"", 30);
        assert!(w.lines().all(|l| l.chars().count() <= 30), "{w}");
        assert_eq!(
            w.replace('\n', " "),
            "\"there are no cups on the table\", \"table_area\""
        );
        assert_eq!(wrap_words("a, b", 30), "a, b");
        assert_eq!(
            wrap_words("averyveryverylongword x", 5),
            "averyveryverylongword\nx"
        );
    }
}
