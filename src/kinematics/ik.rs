//! Numeric inverse kinematics: the joint angles that put the gripper frame at
//! a target, by damped Newton (Levenberg–Marquardt) steps on the pose error
//! with the analytic joint Jacobian of [`crate::kinematics`].
//!
//! The error is the world-frame twist `(p* − p, log(R*·Rᵀ))` that takes the
//! current gripper frame to the target; its Jacobian with respect to the
//! joints is [`kinematics::pose_joint_jacobian`] to first order, so near the
//! solution the steps converge quadratically, and the damping keeps them
//! bounded near singularities and far from the solution.

use crate::error::{Error, Result};
use crate::kinematics;
use crate::model::Model;
use crate::model::frame::{self, Frame};
use crate::model::poses::Pose;
use crate::model::robot::JOINTS;
use nalgebra::{DVector, Matrix6, Vector6};

/// Settings of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Converged when the position error is below this, m…
    pub position_tol: f64,
    /// …and the rotation error below this, rad.
    pub rotation_tol: f64,
    /// Length that weighs rotation against position in the step, m
    /// (a rotation error θ counts as θ·scale of position).
    pub scale: f64,
    /// Iterations allowed.
    pub max_iterations: usize,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            position_tol: 1e-12,
            rotation_tol: 1e-12,
            scale: 0.1,
            max_iterations: 200,
        }
    }
}

/// The world-frame twist `(p* − p, log(R*·Rᵀ))` from `at` to `target`.
pub fn pose_error(target: &Frame, at: &Frame) -> Vector6<f64> {
    let dp = target.p - at.p;
    let dr = frame::log_rotation(&(target.r * at.r.transpose()));
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

fn weighted_norm(e: &Vector6<f64>, scale: f64) -> f64 {
    let mut s = 0.0;
    for a in 0..3 {
        s += e[a] * e[a] + (scale * e[a + 3]).powi(2);
    }
    s.sqrt()
}

/// Joint angles that place model `x`'s gripper frame at `target`, starting
/// from `seed` (the solution found is the one the seed leads to). Joint ranges
/// are not enforced: check them against the result.
pub fn solve(
    model: &Model,
    x: &DVector<f64>,
    target: &Frame,
    seed: &Pose,
    options: &IkOptions,
) -> Result<Pose> {
    let w = Vector6::new(1.0, 1.0, 1.0, options.scale, options.scale, options.scale);
    let mut q = *seed;
    let mut e = pose_error(target, &kinematics::tool_frame(model, x, &q));
    let mut cost = weighted_norm(&e, options.scale);
    let mut lambda = 1e-3;
    for _ in 0..options.max_iterations {
        let dp = e.fixed_rows::<3>(0).norm();
        let dr = e.fixed_rows::<3>(3).norm();
        if dp < options.position_tol && dr < options.rotation_tol {
            return Ok(q);
        }
        let jd = kinematics::pose_joint_jacobian(model, x, &q);
        let j = Matrix6::from_fn(|r, c| w[r] * jd[(r, c)]);
        let ew = e.component_mul(&w);
        let jtj = j.transpose() * j;
        let g = j.transpose() * ew;
        // Levenberg–Marquardt: raise the damping until a step lowers the error.
        let mut accepted = false;
        for _ in 0..30 {
            let a = jtj + Matrix6::identity() * (lambda * lambda);
            let Some(step) = a.cholesky().map(|c| c.solve(&g)) else {
                lambda *= 10.0;
                continue;
            };
            let trial = Pose::from_fn(JOINTS, |k| q[k] + step[k]);
            let et = pose_error(target, &kinematics::tool_frame(model, x, &trial));
            let ct = weighted_norm(&et, options.scale);
            if ct < cost {
                q = trial;
                e = et;
                cost = ct;
                lambda = (lambda * 0.1).max(1e-12);
                accepted = true;
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            break;
        }
    }
    let dp = e.fixed_rows::<3>(0).norm();
    let dr = e.fixed_rows::<3>(3).norm();
    if dp < options.position_tol && dr < options.rotation_tol {
        return Ok(q);
    }
    Err(Error::infeasible(format!(
        "inverse kinematics of robot `{}`: no joint angles reach the target from {:?} rad (left {dp:.3e} m, {dr:.3e} rad off after {} iterations); is it outside the robot's reach?",
        model.robot.name, seed, options.max_iterations
    )))
}

/// Whether `q` lies within `ranges`.
pub fn within(q: &Pose, ranges: &[(f64, f64)]) -> bool {
    q.len() == ranges.len() && q.iter().zip(ranges).all(|(v, r)| (r.0..=r.1).contains(v))
}
