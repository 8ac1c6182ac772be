//! A robot's kinematic model read from URDF: links with their visual primitives, joints with limits and
//! mimics, in an order where every parent comes before its children.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::fmt;

/// A primitive shape, in the link's visual frame (cylinders and capsules along local Z, as in URDF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A box with full side lengths.
    Box {
        /// Side lengths along X, Y, Z.
        size: [f64; 3],
    },
    /// A cylinder along Z.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Length along Z.
        length: f64,
    },
    /// A capsule along Z (length excludes the caps).
    Capsule {
        /// Radius.
        radius: f64,
        /// Length of the cylindrical part.
        length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius.
        radius: f64,
    },
}

/// One visual element of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Visual {
    /// The shape.
    pub shape: Shape,
    /// Pose of the shape in the link frame.
    pub origin: Isometry3<f64>,
    /// Linear RGBA colour from the URDF material (grey when none is given).
    pub color: [f32; 4],
}

/// A link: a rigid body of the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// The URDF link name.
    pub name: String,
    /// Its visual primitives (mesh visuals are refused at load: primitives only).
    pub visuals: Vec<Visual>,
}

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, within limits.
    Revolute,
    /// Rotation about the axis without limits.
    Continuous,
    /// Translation along the axis, within limits.
    Prismatic,
    /// No motion.
    Fixed,
}

/// A joint between a parent and a child link.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The URDF joint name.
    pub name: String,
    /// How it moves.
    pub kind: JointKind,
    /// Index of the parent link in [`RobotModel::links`].
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// Pose of the joint frame in the parent link frame.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Lower and upper position limits (infinite for continuous joints).
    pub limits: (f64, f64),
    /// Maximum speed (rad/s or m/s) from the URDF limit, used by controllers.
    pub velocity: f64,
    /// `Some((leader joint index, multiplier, offset))` when the joint mimics another.
    pub mimic: Option<(usize, f64, f64)>,
}

impl Joint {
    /// Whether the joint has a position of its own (moves, and does not mimic another).
    pub fn is_actuated(&self) -> bool {
        self.kind != JointKind::Fixed && self.mimic.is_none()
    }

    /// The joint's motion at position `q`: rotation about or translation along the axis.
    pub fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_scaled_axis(self.axis * q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(self.axis * q),
                UnitQuaternion::identity(),
            ),
            JointKind::Fixed => Isometry3::identity(),
        }
    }

    /// Clamps a position to the joint's limits.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.limits.0, self.limits.1)
    }
}

/// Why a URDF could not be used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RobotError(pub String);

impl fmt::Display for RobotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RobotError {}

/// The whole kinematic model: links, joints in parent-before-child order, and name lookups.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// The robot's name from the URDF.
    pub name: String,
    /// All links; index 0 is the root link (the base).
    pub links: Vec<Link>,
    /// All joints, each after the joint that moves its parent link.
    pub joints: Vec<Joint>,
    /// For each link, the joint whose child it is (`None` for the root).
    pub parent_joint: Vec<Option<usize>>,
    link_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, yaw] = p.rpy.0;
    // URDF rpy is fixed-axis X, then Y, then Z: R = Rz(yaw) * Ry(pitch) * Rx(roll).
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, yaw),
    )
}

impl RobotModel {
    /// Reads a URDF document. Mesh geometry, floating/planar joints, unknown links and loops are refused with
    /// a message naming the element.
    pub fn from_urdf(text: &str) -> Result<RobotModel, RobotError> {
        let robot = urdf_rs::read_from_string(text)
            .map_err(|e| RobotError(format!("not a readable URDF: {e}")))?;
        let materials: HashMap<&str, [f32; 4]> = robot
            .materials
            .iter()
            .filter_map(|m| m.color.as_ref().map(|c| (m.name.as_str(), rgba(&c.rgba.0))))
            .collect();
        // Find the root link: the one that is no joint's child.
        let children: std::collections::HashSet<&str> =
            robot.joints.iter().map(|j| j.child.link.as_str()).collect();
        let roots: Vec<&urdf_rs::Link> = robot
            .links
            .iter()
            .filter(|l| !children.contains(l.name.as_str()))
            .collect();
        if roots.len() != 1 {
            return Err(RobotError(format!(
                "a URDF needs exactly one root link (a link that is no joint's child); found {}",
                roots.len()
            )));
        }
        // Breadth first from the root, each joint in file order; lookups by name take constant time.
        let mut link_by_name: HashMap<&str, &urdf_rs::Link> = HashMap::new();
        for l in &robot.links {
            link_by_name.entry(l.name.as_str()).or_insert(l);
        }
        let mut joints_of: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &robot.joints {
            joints_of.entry(j.parent.link.as_str()).or_default().push(j);
        }
        let mut order: Vec<&urdf_rs::Link> = vec![roots[0]];
        let mut reached: std::collections::HashSet<&str> =
            std::collections::HashSet::from([roots[0].name.as_str()]);
        let mut joint_order: Vec<&urdf_rs::Joint> = Vec::new();
        let mut i = 0;
        while i < order.len() {
            let name = order[i].name.as_str();
            for &j in joints_of.get(name).map(Vec::as_slice).unwrap_or(&[]) {
                let child = *link_by_name.get(j.child.link.as_str()).ok_or_else(|| {
                    RobotError(format!(
                        "joint '{}' names child link '{}', which does not exist",
                        j.name, j.child.link
                    ))
                })?;
                if !reached.insert(child.name.as_str()) {
                    return Err(RobotError(format!(
                        "link '{}' is reached twice: the joints form a loop",
                        child.name
                    )));
                }
                order.push(child);
                joint_order.push(j);
            }
            i += 1;
        }
        if order.len() != robot.links.len() {
            return Err(RobotError(
                "some links are not connected to the root link".into(),
            ));
        }
        for j in &robot.joints {
            if !link_by_name.contains_key(j.parent.link.as_str()) {
                return Err(RobotError(format!(
                    "joint '{}' names parent link '{}', which does not exist",
                    j.name, j.parent.link
                )));
            }
        }
        let link_index: HashMap<String, usize> = order
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.clone(), i))
            .collect();
        let mut links = Vec::new();
        for l in &order {
            let mut visuals = Vec::new();
            for v in &l.visual {
                let shape = match &v.geometry {
                    urdf_rs::Geometry::Box { size } => Shape::Box { size: size.0 },
                    urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                        radius: *radius,
                        length: *length,
                    },
                    urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                        radius: *radius,
                        length: *length,
                    },
                    urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
                    urdf_rs::Geometry::Mesh { filename, .. } => {
                        return Err(RobotError(format!(
                            "link '{}' uses mesh '{filename}': only primitive shapes are supported",
                            l.name
                        )))
                    }
                };
                let color = v
                    .material
                    .as_ref()
                    .and_then(|m| {
                        m.color
                            .as_ref()
                            .map(|c| rgba(&c.rgba.0))
                            .or_else(|| materials.get(m.name.as_str()).copied())
                    })
                    .unwrap_or([0.6, 0.6, 0.6, 1.0]);
                visuals.push(Visual {
                    shape,
                    origin: pose(&v.origin),
                    color,
                });
            }
            links.push(Link {
                name: l.name.clone(),
                visuals,
            });
        }
        let joint_index: HashMap<String, usize> = joint_order
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.clone(), i))
            .collect();
        let mut joints = Vec::new();
        let mut parent_joint = vec![None; links.len()];
        for (ji, j) in joint_order.iter().enumerate() {
            let kind = match j.joint_type {
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                ref other => {
                    return Err(RobotError(format!(
                        "joint '{}' is {other:?}: only revolute, continuous, prismatic and fixed joints are supported",
                        j.name
                    )))
                }
            };
            let axis = Vector3::from(j.axis.xyz.0);
            let norm = axis.norm();
            if kind != JointKind::Fixed && (norm.is_nan() || norm <= 1e-9) {
                return Err(RobotError(format!("joint '{}' has a zero axis", j.name)));
            }
            let axis = if norm > 1e-9 {
                axis / norm
            } else {
                Vector3::x()
            };
            let limits = match kind {
                JointKind::Continuous | JointKind::Fixed => (f64::NEG_INFINITY, f64::INFINITY),
                _ => {
                    let (lo, hi) = (j.limit.lower, j.limit.upper);
                    if lo > hi {
                        return Err(RobotError(format!(
                            "joint '{}' has lower limit {lo} above upper limit {hi}",
                            j.name
                        )));
                    }
                    (lo, hi)
                }
            };
            let mimic = match &j.mimic {
                Some(m) => {
                    let leader = *joint_index.get(&m.joint).ok_or_else(|| {
                        RobotError(format!(
                            "joint '{}' mimics '{}', which does not exist",
                            j.name, m.joint
                        ))
                    })?;
                    Some((leader, m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0)))
                }
                None => None,
            };
            let child = link_index[&j.child.link];
            parent_joint[child] = Some(ji);
            joints.push(Joint {
                name: j.name.clone(),
                kind,
                parent: link_index[&j.parent.link],
                child,
                origin: pose(&j.origin),
                axis,
                limits,
                velocity: if j.limit.velocity > 0.0 {
                    j.limit.velocity
                } else {
                    1.0
                },
                mimic,
            });
        }
        for j in &joints {
            if let Some((leader, _, _)) = j.mimic {
                if joints[leader].mimic.is_some() {
                    return Err(RobotError(format!(
                        "joint '{}' mimics '{}', which itself mimics another joint",
                        j.name, joints[leader].name
                    )));
                }
            }
        }
        Ok(RobotModel {
            name: robot.name,
            links,
            joints,
            parent_joint,
            link_index,
            joint_index,
        })
    }

    /// The index of the link named `name`.
    pub fn link(&self, name: &str) -> Option<usize> {
        self.link_index.get(name).copied()
    }

    /// The index of the joint named `name`.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joint_index.get(name).copied()
    }

    /// Joint positions at rest: zero, or the nearest limit when zero is outside the limits.
    pub fn rest_positions(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.clamp(0.0)).collect()
    }

    /// The position of joint `i` given all positions, following mimics.
    pub fn position(&self, q: &[f64], i: usize) -> f64 {
        match self.joints[i].mimic {
            Some((leader, m, o)) => q[leader] * m + o,
            None => q[i],
        }
    }

    /// Poses of every link in the world, given the base pose and the joint positions (one per joint; the
    /// entries of fixed and mimic joints are ignored).
    pub fn link_poses(&self, base: &Isometry3<f64>, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut poses = vec![*base; self.links.len()];
        for (i, j) in self.joints.iter().enumerate() {
            poses[j.child] = poses[j.parent] * j.origin * j.motion(self.position(q, i));
        }
        poses
    }

    /// The actuated joints on the path from link `from` down to link `to`, root side first.
    pub fn chain(&self, from: usize, to: usize) -> Option<Vec<usize>> {
        let mut out = Vec::new();
        let mut link = to;
        while link != from {
            let j = self.parent_joint[link]?;
            if self.joints[j].is_actuated() {
                out.push(j);
            }
            link = self.joints[j].parent;
        }
        out.reverse();
        Some(out)
    }
}

fn rgba(c: &[f64; 4]) -> [f32; 4] {
    [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32]
}
