//! The simulated world: rapier3d bodies built from a scene, the robot's base pose and joints, what it holds,
//! and where liquid is. Facts the experiment reports (which cups are in the trash can) are read from where
//! physics put the bodies, never from flags set by actions.

use super::skills::SkillMap;
use crate::robot::RobotModel;
use crate::scene::{Environment, Shape as SceneShape};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use std::fmt;
use std::sync::Arc;

/// Fixed physics time step: 1/60 s.
pub const PHYSICS_DT: f64 = 1.0 / 60.0;

/// A world could not be built from the scene.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorldError(pub String);

impl fmt::Display for WorldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for WorldError {}

/// The shape of a simulated body, with its full extents in metres (cylinders stand along Z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BodyShape {
    /// A box of size x, y, z.
    Box([f64; 3]),
    /// An upright cylinder of diameter `size[0]` and height `size[2]`.
    Cylinder([f64; 3]),
    /// A sphere of diameter `size[0]`.
    Sphere([f64; 3]),
}

impl BodyShape {
    /// The full extents `[x, y, z]`.
    pub fn size(&self) -> [f64; 3] {
        match self {
            BodyShape::Box(s) | BodyShape::Cylinder(s) | BodyShape::Sphere(s) => *s,
        }
    }

    /// Height along Z.
    pub fn height(&self) -> f64 {
        self.size()[2]
    }
}

/// What an asset is for the simulator: something to put things on, or an open container to drop into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AssetKind {
    /// A solid with a top surface (a table, a counter, a coffee machine).
    Surface,
    /// An open-topped container with walls and a bottom (a trash can, a bucket); things dropped in stay in.
    Container,
}

/// A fixed asset of the scene.
#[derive(Debug, Clone)]
pub struct AssetBody {
    /// The asset's name, e.g. `trash_can`.
    pub name: String,
    /// Surface or container.
    pub kind: AssetKind,
    /// Pose of the centre of its base.
    pub pose: Isometry3<f64>,
    /// Shape and extents.
    pub shape: BodyShape,
    /// Litres of liquid poured into it.
    pub liquid: f64,
    /// Whether it is open (for openable assets such as an oven).
    pub open: bool,
    /// How dirty its top is, 0 (clean) to 1.
    pub dirt: f64,
    /// Whether it has a door or lid (`"openable": true`): what is inside is seen only when open.
    pub openable: bool,
    /// What pressing its button pours into containers standing on it (`"dispenses": "coffee"`).
    pub dispenses: Option<String>,
    /// Its rapier body.
    pub handle: RigidBodyHandle,
}

impl AssetBody {
    /// The centre of its top face, in the world.
    pub fn top_center(&self) -> Point3<f64> {
        self.pose * Point3::new(0.0, 0.0, self.shape.height())
    }

    /// Whether a world point lies within the asset's footprint (shrunk by `margin`).
    pub fn footprint_contains(&self, p: &Point3<f64>, margin: f64) -> bool {
        let local = self.pose.inverse() * p;
        let s = self.shape.size();
        match self.shape {
            BodyShape::Cylinder(_) | BodyShape::Sphere(_) => {
                (local.x * local.x + local.y * local.y).sqrt() <= s[0] / 2.0 - margin
            }
            BodyShape::Box(_) => {
                local.x.abs() <= s[0] / 2.0 - margin && local.y.abs() <= s[1] / 2.0 - margin
            }
        }
    }
}

/// A movable object instance, such as `cup_1`.
#[derive(Debug, Clone)]
pub struct ObjectBody {
    /// The instance name.
    pub name: String,
    /// Its type as the planner knows it, e.g. `cup`.
    pub type_name: String,
    /// Shape and extents.
    pub shape: BodyShape,
    /// Litres of liquid it holds.
    pub liquid: f64,
    /// What the liquid is (`coffee`), for rendering and perception.
    pub liquid_kind: String,
    /// A stain left by an earlier drink: the cup is empty but looks used.
    pub stained: bool,
    /// The hidden `stain_strength` (0 to 1: how dense the stain's film is; 0 draws none), if given.
    pub stain_strength: Option<f64>,
    /// The hidden `stain_color` (`#rrggbb`, sRGB), if given; the renderer falls back to coffee brown.
    pub stain_color: Option<String>,
    /// Its rapier body (dynamic, or kinematic while held).
    pub handle: RigidBodyHandle,
}

/// A robot's state in the world: base pose in the plane and joint positions.
#[derive(Debug, Clone)]
pub struct RobotState {
    /// The kinematic model.
    pub model: Arc<RobotModel>,
    /// Base position x, y and heading (radians about Z).
    pub base: [f64; 3],
    /// Joint positions, one per joint of the model.
    pub q: Vec<f64>,
    /// The base's rapier body (kinematic).
    pub handle: RigidBodyHandle,
}

impl RobotState {
    /// The base pose as an isometry.
    pub fn base_pose(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.base[0], self.base[1], 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.base[2]),
        )
    }

    /// World poses of all links.
    pub fn link_poses(&self) -> Vec<Isometry3<f64>> {
        self.model.link_poses(&self.base_pose(), &self.q)
    }
}

/// What the robot holds: the object and its pose in the tool frame.
#[derive(Debug, Clone, Copy)]
pub struct Held {
    /// Index into [`World::objects`].
    pub object: usize,
    /// The object's pose relative to the tool link.
    pub offset: Isometry3<f64>,
}

/// Everything about the world that changes during a run, small enough to keep one per tick for a
/// timeline: object poses and liquid, asset state, the robot's base and joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulated seconds.
    pub time: f64,
    /// Per object: pose, litres of liquid, kind of liquid.
    pub objects: Vec<(Isometry3<f64>, f64, String)>,
    /// Per asset: liquid, dirt, open.
    pub assets: Vec<(f64, f64, bool)>,
    /// Robot base x, y, heading.
    pub base: [f64; 3],
    /// Robot joint positions.
    pub q: Vec<f64>,
    /// The object the robot holds (index into [`World::objects`]).
    pub held: Option<usize>,
}

/// The whole simulated world.
pub struct World {
    /// The physics.
    pub physics: PhysicsWorld,
    /// Fixed assets.
    pub assets: Vec<AssetBody>,
    /// Movable objects.
    pub objects: Vec<ObjectBody>,
    /// The robot.
    pub robot: RobotState,
    /// The held object, if any.
    pub held: Option<Held>,
    /// The tool link the robot grasps with.
    pub tool_link: usize,
    /// The head camera link.
    pub camera_link: usize,
    /// Litres spilled on the floor (poured where no container was).
    pub spilled: f64,
    /// Simulated seconds since the start.
    pub time: f64,
}

fn quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]))
}

/// A pose from a scene position and optional quaternion `[x, y, z, w]`.
pub fn scene_pose(position: [f64; 3], orientation: Option<[f64; 4]>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        orientation
            .map(quat)
            .unwrap_or_else(UnitQuaternion::identity),
    )
}

/// Converts an f64 isometry to rapier's f32 pose.
pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let f: Isometry3<f32> = iso.cast::<f32>();
    Pose::from(f)
}

/// Converts rapier's pose to an f64 isometry.
pub fn from_pose(p: &Pose) -> Isometry3<f64> {
    let f: Isometry3<f32> = (*p).into();
    f.cast::<f64>()
}

fn shape_of(
    shape: Option<&SceneShape>,
    size: Option<[f64; 3]>,
    what: &str,
) -> Result<BodyShape, WorldError> {
    let size =
        size.ok_or_else(|| WorldError(format!("{what} has no size in the simulation extension")))?;
    if size.iter().any(|v| !v.is_finite() || *v <= 0.0) {
        return Err(WorldError(format!(
            "{what} has a size that is not positive: {size:?}"
        )));
    }
    match shape {
        None | Some(SceneShape::Box) => Ok(BodyShape::Box(size)),
        Some(SceneShape::Cylinder) => Ok(BodyShape::Cylinder(size)),
        Some(SceneShape::Sphere) => Ok(BodyShape::Sphere(size)),
        Some(SceneShape::Other(s)) => Err(WorldError(format!(
            "{what} has shape '{s}', which the simulator does not know"
        ))),
    }
}

/// A collider for a solid shape whose body origin is the centre of its base.
fn solid_collider(shape: BodyShape) -> ColliderBuilder {
    let s = shape.size();
    let h = (s[2] / 2.0) as f32;
    match shape {
        BodyShape::Box(_) => ColliderBuilder::cuboid((s[0] / 2.0) as f32, (s[1] / 2.0) as f32, h)
            .translation(Vector::new(0.0, 0.0, h)),
        BodyShape::Cylinder(_) => ColliderBuilder::cylinder(h, (s[0] / 2.0) as f32)
            .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
            .translation(Vector::new(0.0, 0.0, h)),
        BodyShape::Sphere(_) => {
            ColliderBuilder::ball((s[0] / 2.0) as f32).translation(Vector::new(0.0, 0.0, h))
        }
    }
}

/// Wall thickness of containers.
const WALL: f64 = 0.015;

/// Colliders of an open container: a bottom and a ring of wall segments.
fn container_colliders(shape: BodyShape) -> Vec<ColliderBuilder> {
    let s = shape.size();
    let (w, d, h) = (s[0], s[1], s[2]);
    let mut out =
        vec![
            ColliderBuilder::cuboid((w / 2.0) as f32, (d / 2.0) as f32, (WALL / 2.0) as f32)
                .translation(Vector::new(0.0, 0.0, (WALL / 2.0) as f32)),
        ];
    match shape {
        BodyShape::Cylinder(_) | BodyShape::Sphere(_) => {
            let r = w / 2.0 - WALL / 2.0;
            let n = 16;
            let seg = 2.0 * r * (std::f64::consts::PI / n as f64).tan() + 0.004;
            for i in 0..n {
                let a = i as f64 / n as f64 * std::f64::consts::TAU;
                out.push(
                    ColliderBuilder::cuboid(
                        (WALL / 2.0) as f32,
                        (seg / 2.0) as f32,
                        (h / 2.0) as f32,
                    )
                    .position(to_pose(&Isometry3::from_parts(
                        Translation3::new(r * a.cos(), r * a.sin(), h / 2.0),
                        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a),
                    ))),
                );
            }
        }
        BodyShape::Box(_) => {
            for (x, y, hx, hy) in [
                (w / 2.0 - WALL / 2.0, 0.0, WALL / 2.0, d / 2.0),
                (-w / 2.0 + WALL / 2.0, 0.0, WALL / 2.0, d / 2.0),
                (0.0, d / 2.0 - WALL / 2.0, w / 2.0, WALL / 2.0),
                (0.0, -d / 2.0 + WALL / 2.0, w / 2.0, WALL / 2.0),
            ] {
                out.push(
                    ColliderBuilder::cuboid(hx as f32, hy as f32, (h / 2.0) as f32)
                        .translation(Vector::new(x as f32, y as f32, (h / 2.0) as f32)),
                );
            }
        }
    }
    out
}

impl World {
    /// Builds the world from an environment's simulation extension (or, when the file has none, the
    /// default world derived from its sections: [`Environment::effective_sim`]) and a robot model.
    ///
    /// Assets get fixed bodies (containers are marked `"kind": "container"` in the extension), instances
    /// dynamic ones standing where the file puts them, the robot a kinematic base at its start.
    pub fn build(
        env: &Environment,
        robot: Arc<RobotModel>,
        skills: &SkillMap,
    ) -> Result<World, WorldError> {
        let tool_link = skills.tool_link.as_str();
        // Without a simulation block the world is derived from the environment alone (app/scene/derive.rs).
        let sim = env.effective_sim().ok_or_else(|| {
            WorldError("the scene's simulation block ('simulation' key) is not an object".into())
        })?;
        let sim: &crate::scene::Simulation = &sim;
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = PHYSICS_DT as f32;
        // The floor.
        let floor = physics.bodies.insert(RigidBodyBuilder::fixed());
        physics.colliders.insert_with_parent(
            ColliderBuilder::cuboid(20.0, 20.0, 0.05)
                .translation(Vector::new(0.0, 0.0, -0.05))
                .friction(0.9),
            floor,
            &mut physics.bodies,
        );
        let mut assets = Vec::new();
        if let Some(map) = &sim.assets {
            for (name, entry) in map.iter() {
                let Some(body) = entry.valid() else { continue };
                let what = format!("asset '{name}'");
                let shape = shape_of(body.shape.as_ref(), body.size, &what)?;
                let position = body.position.ok_or_else(|| {
                    WorldError(format!(
                        "{what} has no position in the simulation extension"
                    ))
                })?;
                let pose = scene_pose(position, body.orientation);
                let kind = match body.extra.get("kind").and_then(|v| v.as_str()) {
                    Some("container") => AssetKind::Container,
                    _ => AssetKind::Surface,
                };
                let handle = physics
                    .bodies
                    .insert(RigidBodyBuilder::fixed().pose(to_pose(&pose)));
                let colliders = match kind {
                    AssetKind::Surface => vec![solid_collider(shape)],
                    AssetKind::Container => container_colliders(shape),
                };
                for c in colliders {
                    physics.colliders.insert_with_parent(
                        c.friction(0.8),
                        handle,
                        &mut physics.bodies,
                    );
                }
                let dirt = body
                    .extra
                    .get("dirt")
                    .and_then(|v| v.as_f64())
                    .unwrap_or(0.0)
                    .clamp(0.0, 1.0);
                assets.push(AssetBody {
                    name: name.to_string(),
                    kind,
                    pose,
                    shape,
                    liquid: 0.0,
                    open: body.open.unwrap_or(false),
                    dirt,
                    openable: body
                        .extra
                        .get("openable")
                        .and_then(|v| v.as_bool())
                        .unwrap_or(false),
                    dispenses: body
                        .extra
                        .get("dispenses")
                        .and_then(|v| v.as_str())
                        .map(str::to_string),
                    handle,
                });
            }
        }
        let mut objects = Vec::new();
        if let Some(map) = &sim.instances {
            for (name, entry) in map.iter() {
                let Some(inst) = entry.valid() else { continue };
                let what = format!("instance '{name}'");
                let shape = shape_of(inst.body.shape.as_ref(), inst.body.size, &what)?;
                let position = inst.body.position.ok_or_else(|| {
                    WorldError(format!(
                        "{what} has no position in the simulation extension"
                    ))
                })?;
                let pose = scene_pose(position, inst.body.orientation);
                let handle = physics.bodies.insert(
                    RigidBodyBuilder::dynamic()
                        .pose(to_pose(&pose))
                        .linear_damping(0.05)
                        .angular_damping(0.2)
                        .ccd_enabled(true),
                );
                let s = shape.size();
                let volume = s[0] * s[1] * s[2];
                let density = (0.15 / volume).clamp(50.0, 3000.0) as f32;
                physics.colliders.insert_with_parent(
                    solid_collider(shape).density(density).friction(0.7),
                    handle,
                    &mut physics.bodies,
                );
                let hidden = |k: &str| inst.hidden_property(k);
                let has_liquid = hidden("contains_liquid")
                    .and_then(|v| v.as_bool())
                    .unwrap_or(false);
                let litres = hidden("liquid_litres")
                    .and_then(|v| v.as_f64())
                    .unwrap_or(if has_liquid { 0.2 } else { 0.0 });
                objects.push(ObjectBody {
                    name: name.to_string(),
                    type_name: inst.type_name.clone().unwrap_or_else(|| name.to_string()),
                    shape,
                    liquid: if has_liquid { litres } else { 0.0 },
                    liquid_kind: hidden("liquid")
                        .and_then(|v| v.as_str())
                        .unwrap_or("coffee")
                        .to_string(),
                    stained: hidden("stained").and_then(|v| v.as_bool()).unwrap_or(false),
                    stain_strength: hidden("stain_strength").and_then(|v| v.as_f64()),
                    stain_color: hidden("stain_color")
                        .and_then(|v| v.as_str())
                        .map(str::to_string),
                    handle,
                });
            }
        }
        let start = sim.robot.as_ref().and_then(|r| r.valid());
        let mut base = [0.0, 0.0, 0.0];
        if let Some(r) = start {
            let from_loc = r
                .location
                .as_deref()
                .and_then(|l| env.location(l))
                .and_then(|l| l.position.map(|p| scene_pose(p, l.orientation)));
            let pose = match (r.position, from_loc) {
                (Some(p), _) => Some(scene_pose(p, r.orientation)),
                (None, Some(p)) => Some(p),
                _ => None,
            };
            if let Some(p) = pose {
                base = [
                    p.translation.x,
                    p.translation.y,
                    p.rotation.euler_angles().2,
                ];
            }
        }
        let tool = robot
            .link(tool_link)
            .ok_or_else(|| WorldError(format!("the robot has no link '{tool_link}'")))?;
        let camera = robot.link(&skills.camera_link).ok_or_else(|| {
            WorldError(format!(
                "the robot has no camera link '{}'",
                skills.camera_link
            ))
        })?;
        let mut q = robot.rest_positions();
        for (name, v) in &skills.home {
            let j = robot.joint(name).ok_or_else(|| {
                WorldError(format!(
                    "the robot mapping's home pose names joint '{name}', which the URDF lacks"
                ))
            })?;
            q[j] = robot.joints[j].clamp(*v);
        }
        let handle = physics
            .bodies
            .insert(RigidBodyBuilder::kinematic_position_based());
        physics.colliders.insert_with_parent(
            ColliderBuilder::cylinder(0.15, 0.28)
                .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                .translation(Vector::new(0.0, 0.0, 0.15)),
            handle,
            &mut physics.bodies,
        );
        let mut world = World {
            physics,
            assets,
            objects,
            robot: RobotState {
                model: robot,
                base,
                q,
                handle,
            },
            held: None,
            tool_link: tool,
            camera_link: camera,
            spilled: 0.0,
            time: 0.0,
        };
        let bp = to_pose(&world.robot.base_pose());
        if let Some(b) = world.physics.bodies.get_mut(handle) {
            b.set_position(bp, true);
        }
        // A robot that starts holding something.
        if let Some(h) = start.and_then(|r| r.holding.as_deref()) {
            let idx = world.object_index(h).ok_or_else(|| {
                WorldError(format!(
                    "the robot starts holding '{h}', which is no instance"
                ))
            })?;
            world.attach(idx);
        }
        Ok(world)
    }

    /// What changes during a run, for timelines and replays (see [`Snapshot`]).
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            time: self.time,
            objects: (0..self.objects.len())
                .map(|i| {
                    (
                        self.object_pose(i),
                        self.objects[i].liquid,
                        self.objects[i].liquid_kind.clone(),
                    )
                })
                .collect(),
            assets: self
                .assets
                .iter()
                .map(|a| (a.liquid, a.dirt, a.open))
                .collect(),
            base: self.robot.base,
            q: self.robot.q.clone(),
            held: self.held.map(|h| h.object),
        }
    }

    /// The index of the object named `name`.
    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.name == name)
    }

    /// The asset named `name`.
    pub fn asset(&self, name: &str) -> Option<&AssetBody> {
        self.assets.iter().find(|a| a.name == name)
    }

    /// The asset named `name`, mutably.
    pub fn asset_mut(&mut self, name: &str) -> Option<&mut AssetBody> {
        self.assets.iter_mut().find(|a| a.name == name)
    }

    /// The pose of object `i` (centre of its base) as physics has it.
    pub fn object_pose(&self, i: usize) -> Isometry3<f64> {
        self.physics
            .bodies
            .get(self.objects[i].handle)
            .map(|b| from_pose(b.position()))
            .unwrap_or_else(Isometry3::identity)
    }

    /// The centre of object `i`.
    pub fn object_center(&self, i: usize) -> Point3<f64> {
        self.object_pose(i) * Point3::new(0.0, 0.0, self.objects[i].shape.height() / 2.0)
    }

    /// The head camera link's world pose (+X forward, +Z up).
    pub fn camera_pose(&self) -> Isometry3<f64> {
        self.robot.link_poses()[self.camera_link]
    }

    /// The tool link's world pose.
    pub fn tool_pose(&self) -> Isometry3<f64> {
        self.robot.link_poses()[self.tool_link]
    }

    /// Whether object `i` rests on top of `asset` (within its footprint, its base near the top face).
    pub fn is_on(&self, i: usize, asset: &AssetBody) -> bool {
        if self.held.is_some_and(|h| h.object == i) {
            return false;
        }
        let base = self.object_pose(i) * Point3::origin();
        let top = asset.top_center().z;
        asset.kind == AssetKind::Surface
            && asset.footprint_contains(&base, 0.0)
            && (base.z - top).abs() < 0.03
    }

    /// Whether object `i` is inside the container `asset` (centre within the walls, below the rim).
    pub fn is_inside(&self, i: usize, asset: &AssetBody) -> bool {
        if self.held.is_some_and(|h| h.object == i) {
            return false;
        }
        let c = self.object_center(i);
        let base = asset.pose.translation.z;
        asset.footprint_contains(&c, WALL) && c.z > base && c.z < base + asset.shape.height()
    }

    /// Grasps object `i`: it becomes kinematic and follows the tool from now on.
    pub fn attach(&mut self, i: usize) {
        let tool = self.tool_pose();
        let offset = tool.inverse() * self.object_pose(i);
        if let Some(b) = self.physics.bodies.get_mut(self.objects[i].handle) {
            b.set_body_type(RigidBodyType::KinematicPositionBased, true);
        }
        self.held = Some(Held { object: i, offset });
    }

    /// Lets go of the held object: it becomes dynamic again and falls under physics.
    pub fn release(&mut self) -> Option<usize> {
        let h = self.held.take()?;
        if let Some(b) = self.physics.bodies.get_mut(self.objects[h.object].handle) {
            b.set_body_type(RigidBodyType::Dynamic, true);
            b.set_linvel(Vector::ZERO, true);
            b.set_angvel(Vector::ZERO, true);
        }
        Some(h.object)
    }

    /// Advances physics by one fixed step, moving the robot base and the held object kinematically first
    /// and pouring liquid out of a tilted held container.
    pub fn step(&mut self) {
        let base = to_pose(&self.robot.base_pose());
        if let Some(b) = self.physics.bodies.get_mut(self.robot.handle) {
            b.set_next_kinematic_position(base);
        }
        if let Some(h) = self.held {
            let pose = self.tool_pose() * h.offset;
            if let Some(b) = self.physics.bodies.get_mut(self.objects[h.object].handle) {
                b.set_next_kinematic_position(to_pose(&pose));
            }
            self.pour_from(h.object, &pose);
        }
        self.physics.step();
        self.time += PHYSICS_DT;
    }

    /// Moves liquid out of object `i` at `pose` when it is tilted past its rim: into a container below the
    /// mouth, or onto the floor.
    fn pour_from(&mut self, i: usize, pose: &Isometry3<f64>) {
        if self.objects[i].liquid <= 0.0 {
            return;
        }
        let up = pose.rotation * Vector3::z();
        let tilt = up.z.clamp(-1.0, 1.0).acos();
        if tilt < 1.4 {
            return;
        }
        let rate = 0.25 * ((tilt - 1.4) / 0.6).min(1.0); // litres per second
        let amount = (rate * PHYSICS_DT).min(self.objects[i].liquid);
        self.objects[i].liquid -= amount;
        if self.objects[i].liquid < 1e-6 {
            self.objects[i].liquid = 0.0;
        }
        let mouth = pose * Point3::new(0.0, 0.0, self.objects[i].shape.height());
        match self.assets.iter_mut().find(|a| {
            a.kind == AssetKind::Container
                && a.footprint_contains(&mouth, WALL)
                && mouth.z > a.pose.translation.z
        }) {
            Some(a) => a.liquid += amount,
            None => self.spilled += amount,
        }
    }
}
