//! Registering a robot model on a cell as a user does, from what a user has:
//! the joint encoder angles at touched-up points, the known positions of
//! those points, and the model.
//!
//! - **The tool centre point** by the 4-point method: one fixed point in the
//!   cell touched with the tool from several orientations (four, usually).
//!   With `F(q)` the model's flange frame (after joint 6), the TCP offset `t`
//!   (flange frame) and the point `c` (world, unknown) solve
//!   `R(q_k)·t + p(q_k) = c` for every touch in least squares.
//! - **The tool's orientation** by the 6-point method, when taught: the same
//!   point `c` touched by the point `L` along the tool's x axis and then by
//!   the one along its z axis. In the flange frame the axis is
//!   `u = (F(q)⁻¹·c − t) / L`; the taught rotation has the x axis along
//!   `u_x` and the z axis the part of `u_z` normal to it. Untaught, the tool's
//!   orientation is the model's own, which a rig measuring points on the
//!   gripper barely sees (the gripper points turn with the tool frame; on the
//!   default wire rig only the eyelets' millimetres tell them apart, a σ of
//!   tens of mrad), so the model keeps its nominal value.
//! - **The base** on touched-up points of known world positions `c_i`: the
//!   model's TCP positions `F(q_i)·t` fitted onto them by a rigid transform
//!   `W` (Kabsch; three or more points, not collinear).
//!
//! The registered model puts the tool at `W·F(q)·[R_tool, t]`.

use crate::error::{Error, Result};
use crate::identify::evaluate::kabsch;
use crate::kinematics;
use crate::model::calibrated;
use crate::model::frame::{Frame, log_rotation};
use crate::model::poses::Pose;
use crate::model::robot::Robot;
use crate::model::{Model, ParamLayout};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::Serialize;

/// A model registered on a cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Registration {
    /// The world frame from the model's base: `W`.
    #[serde(serialize_with = "frame_json")]
    pub base: Frame,
    /// The tool frame from the flange: the taught (or the model's) rotation,
    /// the taught TCP offset.
    #[serde(serialize_with = "frame_json")]
    pub tool: Frame,
    /// RMS distance of the touches' TCP positions from their fitted common point, m.
    pub tcp_residual: f64,
    /// RMS distance of the registered TCP positions from the known points, m.
    pub base_residual: f64,
    /// How far from a right angle the 6-point method's taught x and z axes
    /// are, rad (`None`: the orientation is the model's own).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub orientation_residual: Option<f64>,
}

/// A frame in `report.json`: `xyz` (m) and `rotation_vector` (axis times angle, rad).
pub(crate) fn frame_json<S: serde::Serializer>(
    f: &Frame,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    #[derive(Serialize)]
    struct Json {
        xyz: [f64; 3],
        rotation_vector: [f64; 3],
    }
    Json {
        xyz: f.p.into(),
        rotation_vector: log_rotation(&f.r).into(),
    }
    .serialize(s)
}

/// The model's flange frame at `q`: the frame of the last joint after its motion.
pub(crate) fn flange(model: &Model, x: &DVector<f64>, q: &Pose) -> Frame {
    kinematics::link_frames(model, x, q)[model.n_joints() - 1]
}

/// The tool centre point taught by the 4-point method from the encoder
/// angles `touches` of one point touched from several orientations: the
/// offset `t` in the flange frame, the point `c` in the world and the RMS
/// distance of the touches' `F(q_k)·t` from `c` (m). Errors when the
/// orientations do not determine `t` (fewer than three, or all about one axis).
pub(crate) fn teach_tcp(
    model: &Model,
    x: &DVector<f64>,
    touches: &[Pose],
) -> Result<(Vector3<f64>, Vector3<f64>, f64)> {
    if touches.len() < 3 {
        return Err(Error::input(format!(
            "the 4-point method: expected at least 3 touches of the point from different orientations, found {}",
            touches.len()
        )));
    }
    let n = touches.len();
    let frames: Vec<Frame> = touches.iter().map(|q| flange(model, x, q)).collect();
    // [R_k  −I]·[t; c] = −p_k
    let mut a = DMatrix::zeros(3 * n, 6);
    let mut b = DVector::zeros(3 * n);
    for (k, f) in frames.iter().enumerate() {
        a.view_mut((3 * k, 0), (3, 3)).copy_from(&f.r);
        for i in 0..3 {
            a[(3 * k + i, 3 + i)] = -1.0;
            b[3 * k + i] = -f.p[i];
        }
    }
    let svd = crate::linalg::svd(a.clone(), true, true).ok_or_else(|| {
        Error::unidentifiable(
            "the 4-point method: the touches' flange frames are not finite, or their SVD did not converge",
        )
    })?;
    let sv = &svd.singular_values;
    if sv.min() <= 1e-6 * sv.max() {
        return Err(Error::unidentifiable(format!(
            "the 4-point method: the {n} touches' orientations do not determine the tool centre point (singular values {:.1e} to {:.1e}); touch the point from orientations turned about two different axes",
            sv.min(),
            sv.max()
        )));
    }
    let z = svd
        .solve(&b, 0.0)
        .map_err(|e| Error::unidentifiable(format!("the 4-point method: {e}")))?;
    let t = Vector3::new(z[0], z[1], z[2]);
    let c = Vector3::new(z[3], z[4], z[5]);
    let ss: f64 = frames
        .iter()
        .map(|f| (f.point(&t) - c).norm_squared())
        .sum();
    Ok((t, c, (ss / n as f64).sqrt()))
}

/// The tool's rotation from the flange taught by the 6-point method (see the
/// module doc): `axes` the encoder angles at which the points `lever` (m)
/// along the tool's x and then z axes touched the point `c` (world) that the
/// TCP `t` (flange frame) was taught on; with how far from a right angle the
/// two axes were, rad. Errors when the lever is not positive or the axes are
/// parallel.
pub(crate) fn teach_orientation(
    model: &Model,
    x: &DVector<f64>,
    (t, c): (&Vector3<f64>, &Vector3<f64>),
    axes: &[Pose; 2],
    lever: f64,
) -> Result<(Matrix3<f64>, f64)> {
    if !(lever.is_finite() && lever > 0.0) {
        return Err(Error::input(format!(
            "the 6-point method: expected a positive distance of the axis points from the TCP, found {lever} m"
        )));
    }
    let axis = |q: &Pose| {
        let f = flange(model, x, q);
        (f.r.transpose() * (c - f.p) - t) / lever
    };
    let (ux, uz) = (axis(&axes[0]), axis(&axes[1]));
    let ex = ux.normalize();
    let z = uz - ex * ex.dot(&uz);
    let apart = z.norm() > 1e-6 * uz.norm() && ex.iter().all(|v| v.is_finite());
    if !apart {
        return Err(Error::unidentifiable(
            "the 6-point method: the touches of the tool's x and z axes give parallel axes; touch the point with the points of two different axes",
        ));
    }
    let ez = z.normalize();
    let skew = (ux.normalize().dot(&uz.normalize())).asin().abs();
    Ok((Matrix3::from_columns(&[ex, ez.cross(&ex), ez]), skew))
}

/// Registers model `x` on a cell: the TCP taught from `tcp` (encoder angles
/// of one point touched from several orientations, `teach_tcp`), the
/// tool's orientation from `orientation` when given (the 6-point method's
/// two touches and their lever, `teach_orientation`), then the base fitted
/// on `base` (encoder angles at points of known world positions, m). Errors
/// name what the touches lack.
pub fn register(
    model: &Model,
    x: &DVector<f64>,
    tcp: &[Pose],
    orientation: Option<(&[Pose; 2], f64)>,
    base: &[(Pose, Vector3<f64>)],
) -> Result<Registration> {
    let (t, c, tcp_residual) = teach_tcp(model, x, tcp)?;
    let (rotation, orientation_residual) = match orientation {
        Some((axes, lever)) => {
            let (r, skew) = teach_orientation(model, x, (&t, &c), axes, lever)?;
            (r, Some(skew))
        }
        None => (
            ParamLayout::gripper_error(model.origin(model.n_joints()), x, model.n_joints()).r,
            None,
        ),
    };
    let at: Vec<Vector3<f64>> = base
        .iter()
        .map(|(q, _)| flange(model, x, q).point(&t))
        .collect();
    let known: Vec<Vector3<f64>> = base.iter().map(|(_, c)| *c).collect();
    let w = kabsch(&at, &known).ok_or_else(|| {
        Error::unidentifiable(format!(
            "registering the base: expected at least 3 touched-up points, not collinear, found {}",
            base.len()
        ))
    })?;
    let ss: f64 = at
        .iter()
        .zip(&known)
        .map(|(p, c)| (w.point(p) - c).norm_squared())
        .sum();
    Ok(Registration {
        base: w,
        tool: Frame { r: rotation, p: t },
        tcp_residual,
        base_residual: (ss / base.len() as f64).sqrt(),
        orientation_residual,
    })
}

impl Registration {
    /// The registered model's tool frame at `q`: `W·F(q)·tool`.
    pub fn tool_frame(&self, model: &Model, x: &DVector<f64>, q: &Pose) -> Frame {
        self.base.mul(&flange(model, x, q)).mul(&self.tool)
    }

    /// Model `x` as a robot asset registered so: its base moved by `W` and its
    /// gripper frame the registered tool (what a controller holds).
    pub fn robot(&self, model: &Model, x: &DVector<f64>) -> Robot {
        let mut robot = calibrated::robot(model, x);
        robot.joints[0].origin = self.base.mul(&robot.joints[0].origin);
        robot.gripper = self.tool;
        robot
    }
}
