//! Screen <-> world for the orbit camera, and CPU ray casting against the world's geometry: assets' boxes
//! and cylinders, objects' bodies at the shown frame, locations' footprints on the floor.

use crate::render::Camera;
use nalgebra::{Isometry3, Matrix4, Point3, Vector3, Vector4};

/// Maps world points to points of the viewport's rectangle and pointer positions to rays, for one camera
/// and rectangle (the same aspect ratio the renderer uses).
#[derive(Debug, Clone, Copy)]
pub struct Projector {
    /// The viewport's rectangle, in points.
    pub rect: egui::Rect,
    vp: Matrix4<f64>,
    inv: Matrix4<f64>,
    eye: Point3<f64>,
}

/// A ray from `origin` along the unit vector `dir`.
#[derive(Debug, Clone, Copy)]
pub struct Ray {
    /// Where it starts (the camera's eye).
    pub origin: Point3<f64>,
    /// Its unit direction.
    pub dir: Vector3<f64>,
}

impl Ray {
    /// The point at distance `t`.
    pub fn at(&self, t: f64) -> Point3<f64> {
        self.origin + self.dir * t
    }

    /// Where the ray meets the horizontal plane at height `z` (only in front of the eye).
    pub fn hit_plane_z(&self, z: f64) -> Option<Point3<f64>> {
        if self.dir.z.abs() < 1e-9 {
            return None;
        }
        let t = (z - self.origin.z) / self.dir.z;
        (t > 0.0 && t.is_finite()).then(|| self.at(t))
    }
}

impl Projector {
    /// The projector of `camera` drawn into `rect`.
    pub fn new(camera: &Camera, rect: egui::Rect) -> Projector {
        let w = rect.width().max(1.0).round() as u32;
        let h = rect.height().max(1.0).round() as u32;
        let vp: Matrix4<f64> = camera.view_projection(w, h).cast::<f64>();
        let inv = vp.try_inverse().unwrap_or_else(Matrix4::identity);
        Projector {
            rect,
            vp,
            inv,
            eye: camera.eye.cast::<f64>(),
        }
    }

    /// The screen position of world point `p`; `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<egui::Pos2> {
        let c = self.vp * Vector4::new(p.x, p.y, p.z, 1.0);
        if c.w <= 1e-6 || !c.w.is_finite() {
            return None;
        }
        let (x, y) = (c.x / c.w, c.y / c.w);
        if !(x.is_finite() && y.is_finite()) || x.abs() > 1e4 || y.abs() > 1e4 {
            return None;
        }
        Some(egui::pos2(
            self.rect.min.x + ((x + 1.0) / 2.0) as f32 * self.rect.width(),
            self.rect.min.y + ((1.0 - y) / 2.0) as f32 * self.rect.height(),
        ))
    }

    /// The ray through screen position `pos`.
    pub fn ray(&self, pos: egui::Pos2) -> Option<Ray> {
        let x = ((pos.x - self.rect.min.x) / self.rect.width().max(1.0)) as f64 * 2.0 - 1.0;
        let y = 1.0 - ((pos.y - self.rect.min.y) / self.rect.height().max(1.0)) as f64 * 2.0;
        let far = self.inv * Vector4::new(x, y, 1.0, 1.0);
        if far.w.abs() < 1e-12 {
            return None;
        }
        let far = Point3::new(far.x / far.w, far.y / far.w, far.z / far.w);
        let dir = far - self.eye;
        let n = dir.norm();
        (n > 1e-9 && n.is_finite()).then(|| Ray {
            origin: self.eye,
            dir: dir / n,
        })
    }

    /// How many screen points one metre along `dir` at `p` spans (0 when it cannot be told).
    pub fn points_per_metre(&self, p: &Point3<f64>, dir: &Vector3<f64>) -> f32 {
        match (self.project(p), self.project(&(p + dir * 0.1))) {
            (Some(a), Some(b)) => (b - a).length() * 10.0,
            _ => 0.0,
        }
    }
}

/// A solid's shape in its own frame, whose origin is the centre of its base (z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solid {
    /// A box of full extents `[x, y, z]`.
    Box([f64; 3]),
    /// An upright cylinder of `radius` and `height`.
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Height, metres.
        height: f64,
    },
    /// A sphere of `radius` standing on its base point.
    Sphere(f64),
    /// A flat disc of `radius` on the base plane (a location's footprint).
    Disc(f64),
}

impl Solid {
    /// The height of its top above its base.
    pub fn height(&self) -> f64 {
        match self {
            Solid::Box(s) => s[2],
            Solid::Cylinder { height, .. } => *height,
            Solid::Sphere(r) => 2.0 * r,
            Solid::Disc(_) => 0.0,
        }
    }

    /// Whether a point given in the solid's frame lies within its footprint.
    pub fn footprint_contains(&self, local: &Point3<f64>) -> bool {
        match self {
            Solid::Box(s) => local.x.abs() <= s[0] / 2.0 && local.y.abs() <= s[1] / 2.0,
            Solid::Cylinder { radius: r, .. } | Solid::Sphere(r) | Solid::Disc(r) => {
                local.x * local.x + local.y * local.y <= r * r
            }
        }
    }
}

/// The distance along `ray` at which it first meets `solid` placed at `pose`, if it does.
pub fn hit(ray: &Ray, pose: &Isometry3<f64>, solid: &Solid) -> Option<f64> {
    let inv = pose.inverse();
    let o = inv * ray.origin;
    let d = inv * ray.dir;
    let t = match *solid {
        Solid::Box(s) => {
            let lo = [-s[0] / 2.0, -s[1] / 2.0, 0.0];
            let hi = [s[0] / 2.0, s[1] / 2.0, s[2]];
            let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
            for k in 0..3 {
                if d[k].abs() < 1e-12 {
                    if o[k] < lo[k] || o[k] > hi[k] {
                        return None;
                    }
                    continue;
                }
                let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                t0 = t0.max(a);
                t1 = t1.min(b);
                if t0 > t1 {
                    return None;
                }
            }
            Some(t0)
        }
        Solid::Cylinder { radius, height } => {
            let mut best: Option<f64> = None;
            let mut take = |t: f64| {
                if t >= 0.0 && t.is_finite() && best.is_none_or(|b| t < b) {
                    best = Some(t);
                }
            };
            // The side.
            let a = d.x * d.x + d.y * d.y;
            if a > 1e-12 {
                let b = 2.0 * (o.x * d.x + o.y * d.y);
                let c = o.x * o.x + o.y * o.y - radius * radius;
                let disc = b * b - 4.0 * a * c;
                if disc >= 0.0 {
                    for t in [
                        (-b - disc.sqrt()) / (2.0 * a),
                        (-b + disc.sqrt()) / (2.0 * a),
                    ] {
                        let z = o.z + d.z * t;
                        if (0.0..=height).contains(&z) {
                            take(t);
                        }
                    }
                }
            }
            // The caps.
            if d.z.abs() > 1e-12 {
                for z in [0.0, height] {
                    let t = (z - o.z) / d.z;
                    let (x, y) = (o.x + d.x * t, o.y + d.y * t);
                    if x * x + y * y <= radius * radius {
                        take(t);
                    }
                }
            }
            best
        }
        Solid::Sphere(r) => {
            let c = Point3::new(0.0, 0.0, r);
            let oc = o - c;
            let b = oc.dot(&d);
            let disc = b * b - (oc.norm_squared() - r * r);
            if disc < 0.0 {
                return None;
            }
            let t = -b - disc.sqrt();
            let t = if t >= 0.0 { t } else { -b + disc.sqrt() };
            (t >= 0.0).then_some(t)
        }
        Solid::Disc(r) => {
            if d.z.abs() < 1e-12 {
                return None;
            }
            let t = -o.z / d.z;
            let (x, y) = (o.x + d.x * t, o.y + d.y * t);
            (t >= 0.0 && x * x + y * y <= r * r).then_some(t)
        }
    };
    t.filter(|t| t.is_finite())
}

/// A world point as a vector of f64 (nalgebra) from `[x, y, z]`.
pub fn point(p: [f64; 3]) -> Point3<f64> {
    Point3::new(p[0], p[1], p[2])
}
