//! The robot: its URDF model, forward kinematics, and inverse kinematics for reaching.
//!
//! Trees never name joints; the simulator turns low-level steps (reach, grasp, look) into joint targets
//! through this module, so another robot is another URDF and skill mapping, not another tree.

mod ik;
mod model;

pub use ik::{solve as solve_ik, IkOptions, IkSolution};
pub use model::{Joint, JointKind, Link, RobotError, RobotModel, Shape, Visual};
