//! Joint compliance under the known static loads (elasto-geometric model).
//!
//! A compliant drive settles where its spring balances the load: the link
//! sits at `q + δq` with `δq_j = c_j·τ_j(q)`, `c_j` the joint's compliance
//! (rad/(N·m), the inverse of its stiffness) and `τ_j` the static torque
//! about joint `j`'s axis of everything downstream of it. The loads are the
//! ones a user knows without measuring the robot's errors, all from the
//! nominal model ([`load_torques`]):
//!
//! - gravity (−z, [`GRAVITY`]) on each link's mass at its centre of mass,
//!   from the robot asset;
//! - each wire's pull at its end, toward its nozzle hole, with the reel's
//!   tension `T0 + k·L` at the nominal length `L` (the rig asset's
//!   `tension_at_zero` and `spring_rate`). At the measured length instead,
//!   the tension would differ by `k·δL`, some 3 mN for a 1 mm error: far
//!   below what gravity's own uncertainty leaves.
//!
//! The torques are taken at the commanded pose `q`, not iterated to the
//! deflected one: the difference, `(∂τ/∂q)·δq·c`, is second order (the test
//! `tests/it/elastic.rs` measures it). So τ depends neither on the geometric
//! parameters nor on the compliances, and the readings' derivative by `c_j`
//! is their joint derivative at `q + δq` times `τ_j(q)`, exactly.

use crate::model::frame::Frame;
use crate::model::{JointKind, Model, ParamLayout};
use nalgebra::{DVector, Vector3};

/// Standard gravity, m/s², along −z of the world (the robot's base frame).
pub const GRAVITY: f64 = 9.81;

/// A point force on the robot: the last joint it is downstream of (0-based),
/// where it acts and the force, world frame.
pub(crate) type PointForce = (usize, Vector3<f64>, Vector3<f64>);

/// The weight of each link at its centre of mass, with the link's frames
/// `frames` (`F_1 … F_6` of [`super::link_frames`]).
pub(crate) fn link_weights(model: &Model, frames: &[Frame]) -> Vec<PointForce> {
    let g = Vector3::new(0.0, 0.0, -GRAVITY);
    model
        .robot
        .joints
        .iter()
        .zip(frames)
        .enumerate()
        .map(|(k, (joint, frame))| (k, frame.point(&joint.link.com), g * joint.link.mass))
        .collect()
}

/// The static torque about each joint's axis of `forces`, with the joint
/// frames `frames` (`F_1 … F_6`): each force counts for the joints it is
/// downstream of.
pub(crate) fn axis_torques(frames: &[Frame], forces: &[PointForce]) -> Vec<f64> {
    frames
        .iter()
        .enumerate()
        .map(|(j, frame)| {
            let axis: Vector3<f64> = frame.r.column(2).into();
            let origin = frame.p;
            forces
                .iter()
                .filter(|(k, _, _)| *k >= j)
                .map(|(_, p, f)| axis.dot(&(p - origin).cross(f)))
                .sum()
        })
        .collect()
}

/// The known static load torque about every joint at commanded pose `q`,
/// N·m (a prismatic joint's: the force along its axis, N), from the nominal
/// model: the links' weights and the wires' pull (none for a tracker rig,
/// whose reflectors pull nothing).
pub fn load_torques(model: &Model, q: &[f64]) -> Vec<f64> {
    let mut frames = Vec::with_capacity(q.len());
    let mut f = Frame::identity();
    for (joint, qj) in model.robot.joints.iter().zip(q) {
        f = joint.kind.moved(&f.mul(&joint.origin), *qj);
        frames.push(f);
    }
    let tool = f.mul(&model.robot.gripper);
    let mut forces = link_weights(model, &frames);
    let hw = &model.rig.hardware;
    for (i, s) in model.rig.sensors.iter().enumerate() {
        let end = tool.point(&model.rig.wire_end(i));
        let d = model.rig.ground[s.ground].xyz - end;
        let length = d.norm();
        if length > 0.0 {
            let tension = hw.tension_at_zero + hw.spring_rate * length;
            forces.push((frames.len() - 1, end, d * (tension / length)));
        }
    }
    joint_loads(model, &frames, &forces)
}

/// The static load on each joint of `model` with the joint frames `frames`
/// under `forces`: the torque about a revolute joint's axis, N·m, and the
/// force along a prismatic joint's, N (what its drive holds; its
/// compliance is in m/N).
pub(crate) fn joint_loads(model: &Model, frames: &[Frame], forces: &[PointForce]) -> Vec<f64> {
    let mut tau = axis_torques(frames, forces);
    for (j, joint) in model.robot.joints.iter().enumerate() {
        if joint.kind == JointKind::Prismatic {
            let axis: Vector3<f64> = frames[j].r.column(2).into();
            tau[j] = forces
                .iter()
                .filter(|(k, _, _)| *k >= j)
                .map(|(_, _, f)| axis.dot(f))
                .sum();
        }
    }
    tau
}

/// The compliances `c_1 … c_N` in `x`, rad/(N·m); `None` for a model without them.
pub(crate) fn compliances(layout: &ParamLayout, x: &DVector<f64>) -> Option<Vec<f64>> {
    let first = layout.compliance(0)?;
    Some((0..layout.joints).map(|j| x[first + j]).collect())
}

/// Where the links settle at commanded pose `q`, with the loads `tau`:
/// `q_j + c_j·τ_j`; `q` itself for a model without compliances.
pub(crate) fn deflect(layout: &ParamLayout, x: &DVector<f64>, q: &[f64], tau: &[f64]) -> Vec<f64> {
    match compliances(layout, x) {
        Some(c) => (0..q.len()).map(|j| q[j] + c[j] * tau[j]).collect(),
        None => q.to_vec(),
    }
}

/// Where the links of `model` with parameters `x` settle at commanded pose
/// `q` under the known loads ([`load_torques`]); `q` itself for a model
/// without compliances.
pub fn deflected(model: &Model, x: &DVector<f64>, q: &[f64]) -> Vec<f64> {
    if !model.layout.joint_compliance {
        return q.to_vec();
    }
    deflect(&model.layout, x, q, &load_torques(model, q))
}
