//! Rig layouts: synthesis of the isotropic layout ([`isotropic`]), a portal
//! generator ([`portal`]), the wire Jacobian with respect to the gripper
//! twist and its isotropy figures, and rig assets written as TOML ([`asset`](crate::model::rig_toml)).
//!
//! The wire Jacobian `J` (one row per sensor) maps the gripper twist — the
//! velocity `v` of the gripper-frame origin and the angular velocity `ω`, both
//! in world axes — to the rates of the wire lengths. A wire from gripper point
//! `p` to nozzle `B`, with `u = (B − p)/|B − p|` and `r = p − o` (`o` the
//! gripper origin), has the row `−[uᵀ, (r × u)ᵀ]`. The layout is isotropic at
//! a pose when `JᵀJ = diag(j, j, j, j′, j′, j′)` there (paper §III.C).

pub mod isotropic;
pub mod portal;

use crate::error::{Error, Result};
use crate::model::JointKind;
use crate::model::frame::Frame;
use crate::model::rig::{Point, Rig};
use crate::model::robot::{JOINTS, Robot};
use nalgebra::{Matrix3, Matrix6, Vector3};
use serde::Serialize;

/// The joint sub-ranges the shipped rigs use (degrees): the gripper faces the frame in front.
pub(super) const DEFAULT_WORKSPACE_DEG: [(f64, f64); JOINTS] = [
    (-25.0, 25.0),
    (-15.0, 25.0),
    (-30.0, 15.0),
    (-40.0, 40.0),
    (-35.0, 35.0),
    (-60.0, 60.0),
];

/// A designed rig's home, radians (metres for a prismatic joint), from
/// `pose` given in degrees (metres): one value per joint of `robot`.
pub(crate) fn pose_of(robot: &Robot, pose: &[f64], what: &str) -> Result<Vec<f64>> {
    if pose.len() != robot.joints.len() {
        return Err(Error::input(format!(
            "{what}: pose: expected {} joint values (one per joint of robot `{}`), found {}",
            robot.joints.len(),
            robot.name,
            pose.len()
        )));
    }
    Ok(robot
        .joints
        .iter()
        .zip(pose)
        .map(|(j, &v)| match j.kind {
            JointKind::Revolute => v.to_radians(),
            JointKind::Prismatic => v,
        })
        .collect())
}

/// A designed rig's workspace about its home `pose` (degrees; metres for a
/// prismatic joint), within the robot's ranges: a six-joint arm's joints get
/// the shipped rigs' sub-ranges; on another arm a revolute joint gets ±20°
/// (±35° for the last three of more than three, the wrist), a prismatic
/// joint a quarter of its travel either way.
pub(crate) fn workspace_about(robot: &Robot, pose: &[f64]) -> Vec<(f64, f64)> {
    let n = robot.joints.len();
    robot
        .joints
        .iter()
        .zip(pose)
        .enumerate()
        .map(|(j, (joint, &q))| {
            let (lo, hi) = joint.range;
            match joint.kind {
                JointKind::Prismatic => {
                    let r = 0.25 * (hi - lo);
                    ((q - r).max(lo), (q + r).min(hi))
                }
                JointKind::Revolute => {
                    let (a, b) = if n == JOINTS {
                        DEFAULT_WORKSPACE_DEG[j]
                    } else if n > 3 && j + 3 >= n {
                        (-35.0, 35.0)
                    } else {
                        (-20.0, 20.0)
                    };
                    ((q + a).to_radians().max(lo), (q + b).to_radians().min(hi))
                }
            }
        })
        .collect()
}

/// Points named `{prefix}1`, `{prefix}2`, … in order.
fn numbered(prefix: &str, points: &[Vector3<f64>]) -> Vec<Point> {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| Point {
            name: format!("{prefix}{}", i + 1),
            xyz: *p,
        })
        .collect()
}

/// The wire Jacobian with respect to the gripper twist at gripper frame `tool`
/// (rows: sensors; columns: `v` then `ω`, world axes, about the gripper origin).
pub(crate) fn twist_jacobian(rig: &Rig, tool: &Frame) -> Vec<[f64; 6]> {
    rig.sensors
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let p = tool.point(&rig.wire_end(i));
            let u = (rig.ground[s.ground].xyz - p).normalize();
            let m = (p - tool.p).cross(&u);
            [-u.x, -u.y, -u.z, -m.x, -m.y, -m.z]
        })
        .collect()
}

/// How far `JᵀJ` of a layout is from `diag(j, j, j, j′, j′, j′)` at one pose.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Isotropy {
    /// `JᵀJ`, translations then rotations (rotation entries in m², mixed in m).
    pub jtj: [[f64; 6]; 6],
    /// `j`: a third of the trace of the translation block.
    pub j: f64,
    /// `j′`: a third of the trace of the rotation block, m².
    pub j_prime: f64,
    /// Largest deviation from `diag(j, j, j, j′, j′, j′)`, each block relative to its
    /// own scale (`j`, `j′`, `√(j·j′)` for the coupling); 0 for an exact isotropic layout.
    pub residual: f64,
    /// Condition number of `J` with rotations taken per the length `√(j′/j)`
    /// (1 when isotropic; infinite when fewer than six sensors).
    pub condition: f64,
}

impl Isotropy {
    /// The isotropy figures of `rig` at the gripper frame `tool`.
    pub fn of(rig: &Rig, tool: &Frame) -> Isotropy {
        let rows = twist_jacobian(rig, tool);
        let mut m = Matrix6::<f64>::zeros();
        for r in &rows {
            for a in 0..6 {
                for b in 0..6 {
                    m[(a, b)] += r[a] * r[b];
                }
            }
        }
        let block = |r0: usize, c0: usize| -> Matrix3<f64> { m.fixed_view::<3, 3>(r0, c0).into() };
        let (t, w, c) = (block(0, 0), block(3, 3), block(0, 3));
        let j = t.trace() / 3.0;
        let j_prime = w.trace() / 3.0;
        let dev = |a: Matrix3<f64>, s: f64| (a - Matrix3::identity() * s).abs().max() / s;
        let residual = dev(t, j)
            .max(dev(w, j_prime))
            .max(c.abs().max() / (j * j_prime).sqrt());
        // Rotations per the characteristic length make the two blocks comparable.
        let length = (j_prime / j).sqrt();
        let mut scaled = m;
        for a in 0..6 {
            for b in 0..6 {
                let s = if a >= 3 { 1.0 / length } else { 1.0 }
                    * if b >= 3 { 1.0 / length } else { 1.0 };
                scaled[(a, b)] *= s;
            }
        }
        // Not decomposable (not finite): no conditioning at all.
        let (lo, hi) = crate::linalg::symmetric_eigen(scaled)
            .map_or((0.0, 1.0), |e| (e.eigenvalues.min(), e.eigenvalues.max()));
        let condition = if lo > hi * 1e-15 {
            (hi / lo).sqrt()
        } else {
            f64::INFINITY
        };
        Isotropy {
            jtj: std::array::from_fn(|a| std::array::from_fn(|b| m[(a, b)])),
            j,
            j_prime,
            residual,
            condition,
        }
    }
}
