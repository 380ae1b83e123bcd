//! Tracker readings and their analytic Jacobians.
//!
//! The tracker frame is `T = T_nom·Trans(x, y, z)·Rx(α)·Ry(β)·Rz(γ)` (its six
//! error parameters), reflector `k` sits at `G_k` in the gripper frame, and
//! the reading is `y_k = T⁻¹·M_0n(q)·G_k` (x y z in the tracker frame, m).
//!
//! A robot parameter moves the reflector at `τ.at(p)` in the world, so
//! `dy = R_Tᵀ·τ.at(p)`; a tracker parameter moves the tracker frame by a
//! twist `τ`, the world point appears to move the other way: `dy = −R_Tᵀ·τ.at(p)`.

use super::{Twist, chain, gripper_point};
use crate::model::Model;
use crate::model::frame::Frame;
use nalgebra::{DMatrix, DVector, Vector3};

/// The tracker frame in the world from the parameter vector and its nominal
/// pose, with the twist of each of its six error parameters.
fn tracker_chain(model: &Model, nominal: &Frame, x: &DVector<f64>) -> (Frame, [Twist; 6]) {
    let i = model.layout.tracker();
    let mut tw = [Twist::translation(Vector3::zeros()); 6];
    for (c, t) in tw.iter_mut().take(3).enumerate() {
        *t = Twist::translation(nominal.r.column(c).into());
    }
    let t = nominal.translate(&Vector3::new(x[i], x[i + 1], x[i + 2]));
    tw[3] = Twist::rotation(t.r.column(0).into(), &t.p);
    let rx = t.rotate_x(x[i + 3]);
    tw[4] = Twist::rotation(rx.r.column(1).into(), &t.p);
    let ry = rx.rotate_y(x[i + 4]);
    tw[5] = Twist::rotation(ry.r.column(2).into(), &t.p);
    (ry.rotate_z(x[i + 5]), tw)
}

/// The tracker frame in the world for parameters `x`; `None` for a wire rig.
pub fn tracker_frame(model: &Model, x: &DVector<f64>) -> Option<Frame> {
    let t = model.rig.tracker.as_ref()?;
    Some(tracker_chain(model, &t.pose, x).0)
}

/// Every reflector's position in the tracker frame at pose `q`, x y z each, m.
pub(crate) fn point_readings(
    model: &Model,
    nominal: &Frame,
    x: &DVector<f64>,
    q: &[f64],
) -> Vec<f64> {
    let inv = tracker_chain(model, nominal, x).0.inverse();
    let tool = super::tool_frame(model, x, q);
    (0..model.rig.gripper.len())
        .flat_map(|k| {
            let y = inv.point(&tool.point(&gripper_point(model, x, k)));
            [y.x, y.y, y.z]
        })
        .collect()
}

/// Readings at one pose into `r` and their Jacobian rows from `row`, as
/// [`super::reading_rows`] does for wires.
pub(crate) fn point_rows(
    model: &Model,
    nominal: &Frame,
    x: &DVector<f64>,
    q: &[f64],
    r: &mut [f64],
    jac: &mut DMatrix<f64>,
    row: usize,
) {
    let c = chain(model, x, q);
    let (tracker, tw) = tracker_chain(model, nominal, x);
    let rt = tracker.r.transpose();
    let inv = tracker.inverse();
    let ti = model.layout.tracker();
    let drg = rt * c.tool.r;
    for k in 0..model.rig.gripper.len() {
        let p = c.tool.point(&gripper_point(model, x, k));
        let y = inv.point(&p);
        let base = row + 3 * k;
        r[3 * k..3 * k + 3].copy_from_slice(&[y.x, y.y, y.z]);
        for (i, t) in c.params.iter().enumerate() {
            let d = rt * t.at(&p);
            for a in 0..3 {
                jac[(base + a, i)] = d[a];
            }
        }
        for (i, t) in tw.iter().enumerate() {
            let d = -(rt * t.at(&p));
            for a in 0..3 {
                jac[(base + a, ti + i)] = d[a];
            }
        }
        let g = model.layout.gripper(k);
        for a in 0..3 {
            for b in 0..3 {
                jac[(base + a, g + b)] = drg[(a, b)];
            }
        }
    }
}

/// Readings' Jacobian with respect to the joint angles (`3·reflectors × 6`).
pub(crate) fn point_joint_jacobian(
    model: &Model,
    nominal: &Frame,
    x: &DVector<f64>,
    q: &[f64],
) -> DMatrix<f64> {
    let c = chain(model, x, q);
    let rt = tracker_chain(model, nominal, x).0.r.transpose();
    let mut jac = DMatrix::zeros(model.n_readings(), model.n_joints());
    for k in 0..model.rig.gripper.len() {
        let p = c.tool.point(&gripper_point(model, x, k));
        for (j, t) in c.joints.iter().enumerate() {
            let d = rt * t.at(&p);
            for a in 0..3 {
                jac[(3 * k + a, j)] = d[a];
            }
        }
    }
    jac
}
