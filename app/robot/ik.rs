//! Inverse kinematics by damped least squares over a joint chain, with joint limits respected.
//!
//! Each iteration computes the geometric Jacobian of the tip, solves `dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e` for the
//! weighted pose error `e`, limits the step, and clamps every joint to its limits. Deterministic: the same
//! start and target give the same answer.

use super::model::{JointKind, RobotModel};
use nalgebra::{DMatrix, DVector, Isometry3, Vector3};

/// Settings for [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Damping λ: larger is steadier near singularities, slower to converge.
    pub damping: f64,
    /// Weight of the orientation error against position (0 = position only).
    pub orientation_weight: f64,
    /// Largest joint change per iteration (radians or metres).
    pub max_step: f64,
    /// Iteration budget.
    pub max_iterations: usize,
    /// Position tolerance in metres for success.
    pub position_tolerance: f64,
    /// Orientation tolerance in radians for success (ignored when the weight is 0).
    pub orientation_tolerance: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            damping: 0.05,
            orientation_weight: 0.3,
            max_step: 0.2,
            max_iterations: 300,
            position_tolerance: 0.005,
            orientation_tolerance: 0.05,
        }
    }
}

/// What [`solve`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint positions (a full vector, only the chain's entries changed).
    pub q: Vec<f64>,
    /// Remaining distance of the tip from the target, metres.
    pub position_error: f64,
    /// Remaining angle between tip and target orientation, radians.
    pub orientation_error: f64,
    /// Whether both errors are within tolerance.
    pub converged: bool,
    /// Iterations used.
    pub iterations: usize,
}

/// Moves the joints in `chain` so that link `tip` reaches `target` (a world pose), starting from `q0`.
pub fn solve(
    model: &RobotModel,
    base: &Isometry3<f64>,
    chain: &[usize],
    tip: usize,
    target: &Isometry3<f64>,
    q0: &[f64],
    opts: &IkOptions,
) -> IkSolution {
    let mut q = q0.to_vec();
    let rows = if opts.orientation_weight > 0.0 { 6 } else { 3 };
    let n = chain.len();
    let mut iterations = 0;
    let (mut pe, mut oe) = errors(model, base, tip, target, &q);
    let done = |pe: f64, oe: f64| {
        pe <= opts.position_tolerance
            && (opts.orientation_weight == 0.0 || oe <= opts.orientation_tolerance)
    };
    while iterations < opts.max_iterations && !done(pe.norm(), oe.norm()) {
        iterations += 1;
        let poses = model.link_poses(base, &q);
        let tip_pos = poses[tip].translation.vector;
        let mut jac = DMatrix::<f64>::zeros(rows, n);
        for (c, &ji) in chain.iter().enumerate() {
            let j = &model.joints[ji];
            let frame = poses[j.parent] * j.origin;
            let axis = frame.rotation * j.axis;
            let origin = frame.translation.vector;
            let (lin, ang) = match j.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    (axis.cross(&(tip_pos - origin)), axis)
                }
                JointKind::Prismatic => (axis, Vector3::zeros()),
                JointKind::Fixed => (Vector3::zeros(), Vector3::zeros()),
            };
            for r in 0..3 {
                jac[(r, c)] = lin[r];
                if rows == 6 {
                    jac[(r + 3, c)] = ang[r] * opts.orientation_weight;
                }
            }
        }
        let mut e = DVector::<f64>::zeros(rows);
        for r in 0..3 {
            e[r] = pe[r];
            if rows == 6 {
                e[r + 3] = oe[r] * opts.orientation_weight;
            }
        }
        let jjt = &jac * jac.transpose() + DMatrix::identity(rows, rows) * opts.damping.powi(2);
        let Some(inv) = jjt.try_inverse() else { break };
        let mut dq = jac.transpose() * inv * e;
        let biggest = dq.amax();
        if biggest > opts.max_step {
            dq *= opts.max_step / biggest;
        }
        for (c, &ji) in chain.iter().enumerate() {
            q[ji] = model.joints[ji].clamp(q[ji] + dq[c]);
        }
        (pe, oe) = errors(model, base, tip, target, &q);
    }
    let (p, o) = (pe.norm(), oe.norm());
    IkSolution {
        converged: done(p, o),
        q,
        position_error: p,
        orientation_error: o,
        iterations,
    }
}

/// Position error and orientation error (as a rotation vector) from the tip to the target.
fn errors(
    model: &RobotModel,
    base: &Isometry3<f64>,
    tip: usize,
    target: &Isometry3<f64>,
    q: &[f64],
) -> (Vector3<f64>, Vector3<f64>) {
    let poses = model.link_poses(base, q);
    let cur = poses[tip];
    let pe = target.translation.vector - cur.translation.vector;
    let oe = (target.rotation * cur.rotation.inverse()).scaled_axis();
    (pe, oe)
}
