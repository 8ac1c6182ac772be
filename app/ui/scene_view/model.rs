//! What the viewport can pick, outline and move: the world's assets and objects as the shown frame has
//! them, the environment's locations, and the poses the environment gives them (what a move edits).

use super::pick::{self, Ray, Solid};
use super::SceneItem;
use crate::robot::{JointKind, Shape as LinkShape};
use crate::scene::{self, Environment, ObjectState};
use crate::sim::{AssetKind, BodyShape, Snapshot, World};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// Wall and bottom thickness of the simulator's open containers (`app/sim/world.rs`): an object dropped
/// into a container stands this high above its base.
pub const CONTAINER_FLOOR: f64 = 0.015;

/// One pickable thing as the shown frame has it.
#[derive(Debug, Clone)]
pub struct Thing {
    /// What it is.
    pub item: SceneItem,
    /// The pose of the centre of its base.
    pub pose: Isometry3<f64>,
    /// Its shape.
    pub solid: Solid,
    /// Its index among the world's assets or objects (none for locations).
    pub index: Option<usize>,
    /// For assets: whether it is an open container.
    pub container: bool,
}

impl Thing {
    /// The centre of its top face.
    pub fn top(&self) -> Point3<f64> {
        self.pose * Point3::new(0.0, 0.0, self.solid.height())
    }

    /// The centre of its body.
    pub fn center(&self) -> Point3<f64> {
        self.pose * Point3::new(0.0, 0.0, self.solid.height() / 2.0)
    }
}

/// The robot's footprint and reach, read from its model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotReach {
    /// Radius of the base's footprint (the base link's widest visual), metres.
    pub footprint: f64,
    /// The shoulder (the first revolute joint on the way from the base to the tool) in the base frame.
    pub shoulder: [f64; 3],
    /// The stretched arm's length from the shoulder to the tool link: the sum of the joint offsets
    /// after the shoulder (an upper bound of what the tool can reach; IK decides).
    pub arm: f64,
}

impl RobotReach {
    /// Footprint and reach of the world's robot.
    pub fn of(world: &World) -> RobotReach {
        let model = &world.robot.model;
        let footprint = model
            .links
            .first()
            .map(|l| {
                l.visuals
                    .iter()
                    .map(|v| {
                        let off = v.origin.translation.vector.xy().norm();
                        off + match &v.shape {
                            LinkShape::Cylinder { radius, .. } => *radius,
                            LinkShape::Box { size } => (size[0].hypot(size[1])) / 2.0,
                            _ => 0.0,
                        }
                    })
                    .fold(0.0, f64::max)
            })
            .filter(|r| *r > 0.05 && r.is_finite())
            .unwrap_or(0.3);
        // The joints from the tool link up to the root, root first.
        let mut joints = Vec::new();
        let mut link = world.tool_link;
        while let Some(j) = model.parent_joint.get(link).copied().flatten() {
            joints.push(j);
            link = model.joints[j].parent;
            if joints.len() > model.joints.len() {
                break;
            }
        }
        joints.reverse();
        let first = joints.iter().position(|&j| {
            matches!(
                model.joints[j].kind,
                JointKind::Revolute | JointKind::Continuous
            )
        });
        let (shoulder, arm) = match first {
            Some(k) => {
                let rest = model.rest_positions();
                let poses = model.link_poses(&Isometry3::identity(), &rest);
                let s = poses[model.joints[joints[k]].child].translation.vector;
                let arm: f64 = joints[k + 1..]
                    .iter()
                    .map(|&j| model.joints[j].origin.translation.vector.norm())
                    .sum();
                ([s.x, s.y, s.z], arm)
            }
            None => ([0.0; 3], 0.0),
        };
        RobotReach {
            footprint,
            shoulder,
            arm,
        }
    }
}

fn solid_of(shape: &BodyShape) -> Solid {
    match *shape {
        BodyShape::Box(s) => Solid::Box(s),
        BodyShape::Cylinder(s) => Solid::Cylinder {
            radius: s[0] / 2.0,
            height: s[2],
        },
        BodyShape::Sphere(s) => Solid::Sphere(s[0] / 2.0),
    }
}

/// The pose of a location from the environment: position and heading.
pub fn location_pose(env: &Environment, name: &str) -> Option<Isometry3<f64>> {
    let loc = env.location(name)?;
    let p = loc.position?;
    if !p.iter().all(|v| v.is_finite()) {
        return None;
    }
    let yaw = scene::yaw_of(loc.orientation.unwrap_or([0.0, 0.0, 0.0, 1.0]));
    Some(yaw_pose(p, if yaw.is_finite() { yaw } else { 0.0 }))
}

/// A pose at `p` turned by `yaw` radians about z.
pub fn yaw_pose(p: [f64; 3], yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
    )
}

/// Everything pickable at the shown frame: assets, objects (at their snapshot poses; the held one is
/// left out), and locations (their footprint discs).
pub fn things(world: &World, snap: &Snapshot, env: &Environment, reach: &RobotReach) -> Vec<Thing> {
    let mut out = Vec::with_capacity(world.assets.len() + world.objects.len() + 8);
    for (i, a) in world.assets.iter().enumerate() {
        out.push(Thing {
            item: SceneItem::Asset(a.name.clone()),
            pose: a.pose,
            solid: solid_of(&a.shape),
            index: Some(i),
            container: a.kind == AssetKind::Container,
        });
    }
    for (i, o) in world.objects.iter().enumerate() {
        if snap.held == Some(i) {
            continue;
        }
        let pose = snap
            .objects
            .get(i)
            .map(|s| s.0)
            .unwrap_or_else(|| world.object_pose(i));
        out.push(Thing {
            item: SceneItem::Instance(o.name.clone()),
            pose,
            solid: solid_of(&o.shape),
            index: Some(i),
            container: false,
        });
    }
    for name in env.location_names() {
        if let Some(pose) = location_pose(env, name) {
            out.push(Thing {
                item: SceneItem::Location(name.to_string()),
                pose,
                solid: Solid::Disc(reach.footprint),
                index: None,
                container: false,
            });
        }
    }
    out
}

/// The nearest thing `ray` meets, with the distance along it.
pub fn pick<'a>(things: &'a [Thing], ray: &Ray) -> Option<(&'a Thing, f64)> {
    things
        .iter()
        .filter_map(|t| pick::hit(ray, &t.pose, &t.solid).map(|d| (t, d)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The highest asset whose footprint holds the point `(x, y)`: where an object put there rests.
pub fn asset_under(things: &[Thing], x: f64, y: f64) -> Option<&Thing> {
    things
        .iter()
        .filter(|t| matches!(t.item, SceneItem::Asset(_)))
        .filter(|t| {
            let local = t.pose.inverse() * Point3::new(x, y, t.pose.translation.z);
            t.solid.footprint_contains(&local)
        })
        .max_by(|a, b| a.top().z.total_cmp(&b.top().z))
}

/// The height an object's base rests at on `asset`: its top for a surface, its floor for a container.
pub fn rest_height(asset: &Thing) -> f64 {
    if asset.container {
        asset.pose.translation.z + CONTAINER_FLOOR
    } else {
        asset.top().z
    }
}

/// The pose the environment gives `item` (what a move starts from): position and yaw (radians), and the
/// quaternion as written. The derived world stands in for a file without a simulation block.
pub fn env_pose(env: &Environment, item: &SceneItem) -> Option<([f64; 3], f64, [f64; 4])> {
    let (p, q) = match item {
        SceneItem::Location(n) => {
            let l = env.location(n)?;
            (l.position?, l.orientation.unwrap_or([0.0, 0.0, 0.0, 1.0]))
        }
        SceneItem::Asset(n) => {
            let sim = env.effective_sim()?;
            let b = sim.asset(n)?;
            (b.position?, b.orientation.unwrap_or([0.0, 0.0, 0.0, 1.0]))
        }
        SceneItem::Instance(n) => {
            let sim = env.effective_sim()?;
            let b = &sim.instance(n)?.body;
            (b.position?, b.orientation.unwrap_or([0.0, 0.0, 0.0, 1.0]))
        }
    };
    let yaw = scene::yaw_of(q);
    (p.iter().all(|v| v.is_finite()) && yaw.is_finite()).then_some((p, yaw, q))
}

/// What an instance stands on or is inside, as the environment says it: the assets whose
/// `asset_object_relations` list it (by instance or type name), with the state, e.g.
/// `"on table (on_something)"`; else the instance's start asset.
pub fn relation_text(env: &Environment, instance: &str) -> String {
    let ty = env.instance_type(instance).map(str::to_string);
    let mut parts = Vec::new();
    for a in env.asset_names() {
        for r in env.relations_of(a) {
            if r.object == instance || Some(&r.object) == ty.as_ref() {
                let word = match r.state {
                    Some(ObjectState::InsideSomething) => "inside",
                    Some(ObjectState::InsideHand) => "in the hand, from",
                    _ => "on",
                };
                let state = r
                    .state
                    .as_ref()
                    .map(|s| format!(" ({s})"))
                    .unwrap_or_default();
                let via = if r.object == instance {
                    String::new()
                } else {
                    format!(", as '{}'", r.object)
                };
                parts.push(format!("{word} {a}{state}{via}"));
            }
        }
    }
    if parts.is_empty() {
        let start = env
            .effective_sim()
            .and_then(|s| s.instance(instance).and_then(|i| i.asset.clone()));
        return match start {
            Some(a) => format!("starts at {a} (no asset_object_relations entry)"),
            None => "not in asset_object_relations".into(),
        };
    }
    parts.join("; ")
}
