//! The minimap: the whole laid-out tree in miniature at the bottom right of the canvas, with the
//! visible part outlined; pressing or dragging in it pans the view there.

use egui::epaint::Mesh;
use egui::{Color32, Painter, Pos2, Rect, Shape, Stroke, StrokeKind, Vec2};

/// The largest the minimap gets, in points.
pub const MAX_SIZE: Vec2 = Vec2::new(180.0, 120.0);
/// Space between the minimap and the canvas's edges.
const MARGIN: f32 = 8.0;

/// Maps canvas coordinates (the layout's) into the minimap and back.
#[derive(Debug, Clone, Copy)]
pub(super) struct Mini {
    /// The minimap on screen.
    pub rect: Rect,
    bounds: Rect,
    scale: f32,
}

impl Mini {
    /// The minimap for a layout spanning `bounds` (canvas units) in a canvas at `canvas` (screen).
    pub fn new(canvas: Rect, bounds: Rect) -> Mini {
        let max = MAX_SIZE.min(canvas.size() * 0.4);
        let scale = (max.x / bounds.width().max(1.0)).min(max.y / bounds.height().max(1.0));
        let size = bounds.size() * scale;
        let rect = Rect::from_min_size(canvas.right_bottom() - size - Vec2::splat(MARGIN), size);
        Mini {
            rect: rect.expand(3.0),
            bounds,
            scale,
        }
    }

    fn inner(self) -> Rect {
        self.rect.shrink(3.0)
    }

    /// A canvas point in the minimap.
    pub fn to_mini(self, p: Pos2) -> Pos2 {
        self.inner().min + (p - self.bounds.min) * self.scale
    }

    /// The canvas point under a minimap point.
    pub fn to_canvas(self, p: Pos2) -> Pos2 {
        self.bounds.min + (p - self.inner().min) / self.scale
    }

    /// Draws the nodes (`(rect, fill)` in canvas units) and the visible part `visible` (canvas units).
    pub fn paint(
        &self,
        painter: &Painter,
        nodes: impl Iterator<Item = (Rect, Color32)>,
        visible: Rect,
    ) {
        painter.rect(
            self.rect,
            3.0,
            Color32::from_rgba_unmultiplied(250, 250, 252, 235),
            Stroke::new(1.0, Color32::from_gray(120)),
            StrokeKind::Inside,
        );
        let mut mesh = Mesh::default();
        for (r, fill) in nodes {
            let m = Rect::from_min_max(self.to_mini(r.min), self.to_mini(r.max));
            // At least a pixel, so small nodes stay visible.
            let m = Rect::from_min_size(m.min, m.size().max(Vec2::splat(1.0)));
            let fill = if fill == super::look::IDLE {
                Color32::from_gray(120)
            } else {
                fill
            };
            mesh.add_colored_rect(m, fill);
        }
        painter.add(Shape::mesh(mesh));
        let v = Rect::from_min_max(self.to_mini(visible.min), self.to_mini(visible.max))
            .intersect(self.inner().expand(1.0));
        painter.rect_stroke(
            v,
            1.0,
            Stroke::new(1.5, Color32::from_rgb(30, 110, 240)),
            StrokeKind::Inside,
        );
    }
}
