//! What the world looks like: the simulated world turned into the renderer's primitives, and the cameras
//! it is seen from (the robot's head camera, an overview).

use super::world::{AssetBody, AssetKind, BodyShape, ObjectBody, Snapshot, World};
use crate::render::{Camera, Group, ObjectId, Part, Primitive, RenderScene, Shape};
use crate::robot::Shape as LinkShape;
use nalgebra::{Isometry3, Point3, Vector3};

/// Coffee brown, linear RGB.
const COFFEE: [f32; 4] = [0.11, 0.045, 0.015, 1.0];

/// Dried coffee, linear RGBA; alpha is the densest coverage of the stain pattern. This is the stain of
/// strength 1 and of an instance that gives no `stain_strength`.
const STAIN: [f32; 4] = [0.24, 0.11, 0.04, 0.9];

/// An sRGB `#rrggbb` colour as linear RGB, or `None` if it is not one.
fn hex_linear(text: &str) -> Option<[f32; 3]> {
    let hex = text.trim().strip_prefix('#')?;
    if hex.len() != 6 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let channel = |i: usize| -> Option<f32> {
        let c = u8::from_str_radix(hex.get(i..i + 2)?, 16).ok()? as f32 / 255.0;
        Some(if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        })
    };
    Some([channel(0)?, channel(2)?, channel(4)?])
}

/// The stain colour of object `o` (linear RGBA): its hidden `stain_color` (else dried coffee) with the
/// densest coverage scaled by its hidden `stain_strength` (0 to 1; absent: 1, today's look). A colour
/// that is not `#rrggbb` falls back to coffee, since a picture cannot report an error.
fn stain_color(o: &ObjectBody) -> [f32; 4] {
    let rgb = o
        .stain_color
        .as_deref()
        .and_then(hex_linear)
        .unwrap_or([STAIN[0], STAIN[1], STAIN[2]]);
    let strength = o
        .stain_strength
        .filter(|s| s.is_finite())
        .unwrap_or(1.0)
        .clamp(0.0, 1.0) as f32;
    [rgb[0], rgb[1], rgb[2], STAIN[3] * strength]
}

fn f32s(iso: &Isometry3<f64>) -> Isometry3<f32> {
    iso.cast::<f32>()
}

/// A colour for an asset or object: the file's `color` if any, else one by name.
fn palette(name: &str) -> [f32; 4] {
    let n = name.to_lowercase();
    let rgb = if n.contains("table") || n.contains("counter") {
        [0.42, 0.22, 0.09]
    } else if n.contains("trash") || n.contains("bin") {
        [0.12, 0.36, 0.2]
    } else if n.contains("bucket") {
        [0.1, 0.28, 0.65]
    } else if n.contains("oven") {
        [0.45, 0.46, 0.48]
    } else if n.contains("machine") {
        [0.08, 0.08, 0.09]
    } else if n.contains("cup") || n.contains("mug") {
        [0.85, 0.85, 0.82]
    } else if n.contains("cloth") || n.contains("towel") || n.contains("sponge") {
        [0.1, 0.45, 0.75]
    } else if n.contains("cookie") {
        [0.62, 0.38, 0.14]
    } else if n.contains("tray") {
        [0.5, 0.5, 0.52]
    } else {
        [0.55, 0.55, 0.55]
    };
    [rgb[0], rgb[1], rgb[2], 1.0]
}

fn shape_center(pose: &Isometry3<f64>, h: f64) -> Isometry3<f32> {
    f32s(&(pose * Isometry3::translation(0.0, 0.0, h / 2.0)))
}

fn solid(shape: BodyShape) -> Shape {
    let s = shape.size();
    match shape {
        BodyShape::Box(_) => Shape::Box {
            size: [s[0] as f32, s[1] as f32, s[2] as f32],
        },
        BodyShape::Cylinder(_) => Shape::Cylinder {
            radius: (s[0] / 2.0) as f32,
            length: s[2] as f32,
        },
        BodyShape::Sphere(_) => Shape::Sphere {
            radius: (s[0] / 2.0) as f32,
        },
    }
}

/// The primitives of asset `a`, tagged with `id` (its liquid and dirt with their own parts of it).
fn asset_primitives(a: &AssetBody, id: ObjectId, highlight: bool, out: &mut RenderScene) {
    let color = palette(&a.name);
    let s = a.shape.size();
    match (a.kind, a.shape) {
        (AssetKind::Surface, BodyShape::Box(_))
            if a.name.contains("table") || a.name.contains("counter") =>
        {
            // A top and four legs read as a table.
            let top = 0.04_f64.min(s[2]);
            out.push(
                Primitive::new(
                    Shape::Box {
                        size: [s[0] as f32, s[1] as f32, top as f32],
                    },
                    f32s(&(a.pose * Isometry3::translation(0.0, 0.0, s[2] - top / 2.0))),
                )
                .with_color(color)
                .with_gloss(0.25)
                .highlighted(highlight)
                .with_id(id),
            );
            let leg = 0.05;
            for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                let x = sx * (s[0] / 2.0 - leg);
                let y = sy * (s[1] / 2.0 - leg);
                out.push(
                    Primitive::new(
                        Shape::Box {
                            size: [leg as f32, leg as f32, (s[2] - top) as f32],
                        },
                        f32s(&(a.pose * Isometry3::translation(x, y, (s[2] - top) / 2.0))),
                    )
                    .with_rgb(0.25, 0.25, 0.27)
                    .with_id(id),
                );
            }
            if a.dirt > 0.0 {
                out.push(
                    Primitive::new(
                        Shape::Plane {
                            size: [(s[0] * 0.6) as f32, (s[1] * 0.5) as f32],
                            tile: 0.0,
                        },
                        f32s(&(a.pose * Isometry3::translation(0.0, 0.0, s[2] + 0.001))),
                    )
                    .with_color([0.2, 0.13, 0.05, (0.85 * a.dirt) as f32])
                    .with_id(id.with_part(Part::Stain)),
                );
            }
        }
        (AssetKind::Container, BodyShape::Cylinder(_) | BodyShape::Sphere(_)) => {
            let (r, h) = ((s[0] / 2.0) as f32, s[2] as f32);
            let pose = shape_center(&a.pose, s[2]);
            out.push(
                Primitive::new(
                    Shape::Cup {
                        radius: r,
                        height: h,
                    },
                    pose,
                )
                .with_color(color)
                .highlighted(highlight)
                .with_id(id),
            );
            if a.liquid > 0.0 {
                let capacity = std::f64::consts::PI * (s[0] / 2.0).powi(2) * s[2] * 1000.0;
                let fill = (a.liquid / capacity * 4.0).clamp(0.03, 0.95) as f32;
                out.push(
                    Primitive::liquid_in_cup(pose, r, h, fill, COFFEE)
                        .with_id(id.with_part(Part::Liquid)),
                );
            }
        }
        (AssetKind::Container, BodyShape::Box(_)) => {
            let wall = 0.02;
            let pieces = [
                ([s[0], s[1], wall], [0.0, 0.0, wall / 2.0]),
                (
                    [wall, s[1], s[2]],
                    [s[0] / 2.0 - wall / 2.0, 0.0, s[2] / 2.0],
                ),
                (
                    [wall, s[1], s[2]],
                    [-s[0] / 2.0 + wall / 2.0, 0.0, s[2] / 2.0],
                ),
                (
                    [s[0], wall, s[2]],
                    [0.0, s[1] / 2.0 - wall / 2.0, s[2] / 2.0],
                ),
                (
                    [s[0], wall, s[2]],
                    [0.0, -s[1] / 2.0 + wall / 2.0, s[2] / 2.0],
                ),
            ];
            for (size, at) in pieces {
                out.push(
                    Primitive::new(
                        Shape::Box {
                            size: [size[0] as f32, size[1] as f32, size[2] as f32],
                        },
                        f32s(&(a.pose * Isometry3::translation(at[0], at[1], at[2]))),
                    )
                    .with_color(color)
                    .highlighted(highlight)
                    .with_id(id),
                );
            }
            if a.openable && !a.open {
                // A closed door or lid: a translucent top over the box.
                out.push(
                    Primitive::new(
                        Shape::Box {
                            size: [s[0] as f32, s[1] as f32, wall as f32],
                        },
                        f32s(&(a.pose * Isometry3::translation(0.0, 0.0, s[2] - wall / 2.0))),
                    )
                    .with_color([0.1, 0.1, 0.12, 0.85])
                    .with_id(id),
                );
            }
        }
        _ => {
            out.push(
                Primitive::new(solid(a.shape), shape_center(&a.pose, s[2]))
                    .with_color(color)
                    .highlighted(highlight)
                    .with_id(id),
            );
        }
    }
}

/// The primitives of object `o` at `pose`, tagged with `id` (its liquid and stain with their own parts).
fn object_primitives(
    o: &ObjectBody,
    pose: &Isometry3<f64>,
    id: ObjectId,
    highlight: bool,
    out: &mut RenderScene,
) {
    let s = o.shape.size();
    let center = shape_center(pose, s[2]);
    let color = palette(&o.type_name);
    let is_cup = ["cup", "mug", "glass"]
        .iter()
        .any(|w| o.type_name.contains(w));
    if is_cup && matches!(o.shape, BodyShape::Cylinder(_)) {
        let (r, h) = ((s[0] / 2.0) as f32, s[2] as f32);
        out.push(
            Primitive::new(
                Shape::Cup {
                    radius: r,
                    height: h,
                },
                center,
            )
            .with_color(color)
            .highlighted(highlight)
            .with_id(id),
        );
        if o.liquid > 1e-4 {
            let capacity = std::f64::consts::PI * (s[0] / 2.0).powi(2) * s[2] * 1000.0;
            let fill = (o.liquid / (capacity * 0.8)).clamp(0.05, 0.95) as f32;
            out.push(
                Primitive::liquid_in_cup(center, r, h, fill, COFFEE)
                    .with_id(id.with_part(Part::Liquid)),
            );
        } else if o.stained && stain_color(o)[3] > 0.0 {
            // Dried coffee on the bottom: a ring and blotches, the white cup showing between them. Empty,
            // but it has held coffee. Strength 0 means no stain at all.
            out.push(
                Primitive::stain_in_cup(center, r, h, stain_color(o))
                    .with_id(id.with_part(Part::Stain)),
            );
        }
    } else {
        out.push(
            Primitive::new(solid(o.shape), center)
                .with_color(color)
                .highlighted(highlight)
                .with_id(id),
        );
    }
}

fn link_shape(s: &LinkShape) -> Shape {
    match *s {
        LinkShape::Box { size } => Shape::Box {
            size: [size[0] as f32, size[1] as f32, size[2] as f32],
        },
        LinkShape::Cylinder { radius, length } => Shape::Cylinder {
            radius: radius as f32,
            length: length as f32,
        },
        LinkShape::Capsule { radius, length } => Shape::Capsule {
            radius: radius as f32,
            length: length as f32,
        },
        LinkShape::Sphere { radius } => Shape::Sphere {
            radius: radius as f32,
        },
    }
}

/// The world as primitives: floor, assets, objects (with liquid and stains) and the robot's links. Each
/// primitive carries the [`ObjectId`] of what it shows (`Group::Object` by object index, `Group::Asset` by
/// asset index, `Group::Robot` by link index; liquid and stains as their own parts), so id renders tell
/// which pixels show which thing.
/// `highlight` names an object or asset (instance, type or asset name) to outline, such as the current
/// action's target.
pub fn scene_of(world: &World, highlight: Option<&str>) -> RenderScene {
    scene_of_snapshot(world, &world.snapshot(), highlight)
}

/// The world as it was at `snap` (a moment recorded earlier in the same run), for timelines: the static
/// parts (shapes, names, the robot model) come from `world`, everything that moves from the snapshot.
pub fn scene_of_snapshot(world: &World, snap: &Snapshot, highlight: Option<&str>) -> RenderScene {
    let mut out = RenderScene::new().with_floor(12.0, 0.5, [0.78, 0.74, 0.68]);
    for p in &mut out.primitives {
        p.id = ObjectId::new(Group::Scenery, 0, Part::Body);
    }
    for (i, a) in world.assets.iter().enumerate() {
        let mut a = a.clone();
        if let Some(s) = snap.assets.get(i) {
            (a.liquid, a.dirt, a.open) = *s;
        }
        let id = ObjectId::new(Group::Asset, i, Part::Body);
        asset_primitives(&a, id, highlight == Some(a.name.as_str()), &mut out);
    }
    for (i, o) in world.objects.iter().enumerate() {
        let lit = highlight.is_some_and(|h| h == o.name || h == o.type_name);
        let mut o = o.clone();
        let pose = match snap.objects.get(i) {
            Some((pose, liquid, kind)) => {
                o.liquid = *liquid;
                o.liquid_kind = kind.clone();
                *pose
            }
            None => world.object_pose(i),
        };
        object_primitives(&o, &pose, ObjectId::object(i), lit, &mut out);
    }
    let mut robot = world.robot.clone();
    robot.base = snap.base;
    if snap.q.len() == robot.q.len() {
        robot.q = snap.q.clone();
    }
    let poses = robot.link_poses();
    for (k, (link, pose)) in robot.model.links.iter().zip(&poses).enumerate() {
        for v in &link.visuals {
            let p = pose * v.origin;
            out.push(
                Primitive::new(link_shape(&v.shape), f32s(&p))
                    .with_color(v.color)
                    .with_gloss(0.4)
                    .with_id(ObjectId::new(Group::Robot, k, Part::Body)),
            );
        }
    }
    out
}

/// The head camera as it was at `snap`.
pub fn head_camera_at(world: &World, snap: &Snapshot) -> Camera {
    let mut robot = world.robot.clone();
    robot.base = snap.base;
    if snap.q.len() == robot.q.len() {
        robot.q = snap.q.clone();
    }
    let pose = robot.link_poses()[world.camera_link];
    Camera::from_pose(&f32s(&pose)).with_fovy_degrees(60.0)
}

/// The robot's head camera (+X of the camera link forward), 60 degrees vertical field of view.
pub fn head_camera(world: &World) -> Camera {
    Camera::from_pose(&f32s(&world.camera_pose())).with_fovy_degrees(60.0)
}

/// A camera looking at the whole scene from above a corner, framing every asset and the robot.
pub fn overview_camera(world: &World) -> Camera {
    let mut lo = Vector3::new(f64::MAX, f64::MAX, 0.0);
    let mut hi = Vector3::new(f64::MIN, f64::MIN, 1.0);
    let b = world.robot.base;
    let mut grow = |p: Vector3<f64>| {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    };
    grow(Vector3::new(b[0], b[1], 1.4));
    for a in &world.assets {
        grow(a.top_center().coords);
        grow(a.pose.translation.vector);
    }
    let center = (lo + hi) / 2.0;
    let extent = (hi - lo).norm().max(1.5);
    let eye = center + Vector3::new(-0.9, -0.75, 0.8).normalize() * extent * 0.95;
    let target = Point3::new(center.x, center.y, 0.45);
    Camera::look_at(
        Point3::new(eye.x as f32, eye.y as f32, eye.z as f32),
        Point3::new(target.x as f32, target.y as f32, target.z as f32),
    )
    .with_fovy_degrees(50.0)
}
