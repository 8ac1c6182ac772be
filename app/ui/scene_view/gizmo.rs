//! A small translate / rotate gizmo on egui's painter: arrows along world x, y (and z), a square in the
//! middle for moving in the floor plane (or onto what is under the pointer), and a ring for the yaw.
//!
//! transform-gizmo-egui was the first choice, but its only release for egui 0.36 (0.10.0) requires Rust
//! 1.96 (`rust-version = "1.96.0"` in its Cargo.toml; cargo refuses it on 1.95), and 0.9 is built on
//! egui 0.34. This one needs nothing beyond egui and nalgebra and draws the same way on wasm32.

use super::pick::{Projector, Ray};
use nalgebra::{Point3, Vector3};

/// A part of the gizmo that can be dragged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Handle {
    /// Along world x.
    X,
    /// Along world y.
    Y,
    /// Along world z (up).
    Z,
    /// In the floor plane; objects follow the surface under the pointer when surface snapping is on.
    Plane,
    /// Turning about z.
    Yaw,
}

/// Where the gizmo is drawn this frame, in screen points.
#[derive(Debug, Clone)]
pub struct Gizmo {
    /// The world point it sits on (the base centre of the selection).
    pub origin: Point3<f64>,
    /// The arrows' length in metres (scaled with the distance to the eye, so it keeps its screen size).
    pub length: f64,
    /// The screen position of the origin.
    pub center: egui::Pos2,
    /// Arrow ends per axis handle.
    pub arrows: Vec<(Handle, egui::Pos2)>,
    /// The yaw ring, as a closed polyline.
    pub ring: Vec<egui::Pos2>,
}

/// Half the side of the plane handle's square, points.
const SQUARE: f32 = 8.0;

fn axis(h: Handle) -> Vector3<f64> {
    match h {
        Handle::X => Vector3::x(),
        Handle::Y => Vector3::y(),
        _ => Vector3::z(),
    }
}

fn color(h: Handle, hot: bool) -> egui::Color32 {
    let c = match h {
        Handle::X => egui::Color32::from_rgb(0xe5, 0x48, 0x48),
        Handle::Y => egui::Color32::from_rgb(0x3c, 0xb0, 0x50),
        Handle::Z => egui::Color32::from_rgb(0x3b, 0x82, 0xf6),
        Handle::Plane => egui::Color32::from_rgb(0xf0, 0xc0, 0x30),
        Handle::Yaw => egui::Color32::from_rgb(0xff, 0xa5, 0x20),
    };
    if hot {
        egui::Color32::WHITE
    } else {
        c
    }
}

fn dist_to_segment(p: egui::Pos2, a: egui::Pos2, b: egui::Pos2) -> f32 {
    let ab = b - a;
    let t = if ab.length_sq() > 0.0 {
        ((p - a).dot(ab) / ab.length_sq()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).length()
}

impl Gizmo {
    /// The gizmo at `origin` as `proj` shows it; `with_z` adds the up arrow. `None` when the origin is
    /// behind the camera.
    pub fn new(
        proj: &Projector,
        eye: Point3<f64>,
        origin: Point3<f64>,
        with_z: bool,
    ) -> Option<Gizmo> {
        let center = proj.project(&origin)?;
        let length = ((eye - origin).norm() * 0.09).clamp(0.08, 3.0);
        let mut arrows = Vec::new();
        let mut handles = vec![Handle::X, Handle::Y];
        if with_z {
            handles.push(Handle::Z);
        }
        for h in handles {
            if let Some(end) = proj.project(&(origin + axis(h) * length)) {
                arrows.push((h, end));
            }
        }
        let r = length * 0.8;
        let ring = (0..=40)
            .filter_map(|k| {
                let a = k as f64 / 40.0 * std::f64::consts::TAU;
                proj.project(&(origin + Vector3::new(r * a.cos(), r * a.sin(), 0.0)))
            })
            .collect();
        Some(Gizmo {
            origin,
            length,
            center,
            arrows,
            ring,
        })
    }

    /// The handle under screen point `p`, if any (the square first, then the arrows, then the ring).
    pub fn handle_at(&self, p: egui::Pos2) -> Option<Handle> {
        if (p - self.center).abs().max_elem() <= SQUARE + 2.0 {
            return Some(Handle::Plane);
        }
        let mut best: Option<(Handle, f32)> = None;
        for (h, end) in &self.arrows {
            let start = self.center + (*end - self.center) * 0.2;
            let d = dist_to_segment(p, start, *end);
            if d <= 8.0 && best.is_none_or(|b| d < b.1) {
                best = Some((*h, d));
            }
        }
        if let Some((h, _)) = best {
            return Some(h);
        }
        let near_ring = self
            .ring
            .windows(2)
            .any(|w| dist_to_segment(p, w[0], w[1]) <= 6.0);
        near_ring.then_some(Handle::Yaw)
    }

    /// A screen point to grab `h` at (the arrows at 70% of their length, the ring on its first point
    /// drawn, the square at its centre).
    pub fn grab_point(&self, h: Handle) -> Option<egui::Pos2> {
        match h {
            Handle::Plane => Some(self.center),
            Handle::Yaw => self.ring.get(self.ring.len() / 8).copied(),
            _ => self
                .arrows
                .iter()
                .find(|a| a.0 == h)
                .map(|(_, end)| self.center + (*end - self.center) * 0.7),
        }
    }

    /// Draws the gizmo; `hot` is the handle hovered or dragged.
    pub fn paint(&self, painter: &egui::Painter, hot: Option<Handle>) {
        let shadow = egui::Stroke::new(5.0, egui::Color32::from_black_alpha(110));
        if self.ring.len() > 1 {
            painter.add(egui::Shape::line(self.ring.clone(), shadow));
            painter.add(egui::Shape::line(
                self.ring.clone(),
                egui::Stroke::new(2.5, color(Handle::Yaw, hot == Some(Handle::Yaw))),
            ));
        }
        for (h, end) in &self.arrows {
            let c = color(*h, hot == Some(*h));
            painter.line_segment([self.center, *end], shadow);
            painter.line_segment([self.center, *end], egui::Stroke::new(3.0, c));
            let dir = (*end - self.center).normalized();
            let side = egui::vec2(-dir.y, dir.x);
            painter.add(egui::Shape::convex_polygon(
                vec![*end + dir * 10.0, *end + side * 5.0, *end - side * 5.0],
                c,
                egui::Stroke::NONE,
            ));
        }
        let sq = egui::Rect::from_center_size(self.center, egui::vec2(SQUARE, SQUARE) * 2.0);
        painter.rect_filled(sq, 2.0, color(Handle::Plane, hot == Some(Handle::Plane)));
        painter.rect_stroke(
            sq,
            2.0,
            egui::Stroke::new(1.0, egui::Color32::BLACK),
            egui::StrokeKind::Outside,
        );
    }
}

/// The screen angle of `p` around `center`, counter-clockwise as seen from above (screen y points down).
pub fn screen_angle(center: egui::Pos2, p: egui::Pos2) -> f64 {
    let d = p - center;
    (-(d.y as f64)).atan2(d.x as f64)
}

/// The movement along axis `h` (x or y) from the floor-plane point `start` to where `ray` meets the
/// plane at the same height.
pub fn along_axis(h: Handle, start: &Point3<f64>, ray: &Ray) -> Option<f64> {
    let p = ray.hit_plane_z(start.z)?;
    Some((p - start).dot(&axis(h)))
}

/// The movement up from screen `start` to `now` for the z arrow at `origin`: the pointer's movement
/// along the arrow's screen direction, in metres.
pub fn along_z(
    proj: &Projector,
    origin: &Point3<f64>,
    start: egui::Pos2,
    now: egui::Pos2,
) -> Option<f64> {
    let a = proj.project(origin)?;
    let b = proj.project(&(origin + Vector3::z() * 0.1))?;
    let u = (b - a) * 10.0;
    if u.length_sq() < 1.0 {
        return None;
    }
    Some(((now - start).dot(u) / u.length_sq()) as f64)
}
