//! Evaluation: the paper's indices E_T and E_T^max from readings, and, where
//! the truth is known, gripper pose errors E_Spos and E_Srot.
//!
//! Wire lengths cannot tell where the world frame is, nor how the gripper
//! frame is defined, so before poses are compared the estimated model is
//! expressed in the true model's frames: the world by a least-squares rigid
//! fit of the ground points, the gripper frame by one of the gripper points'
//! fits (see [`align`]). Both raw and aligned figures are reported.

use crate::identify::{Measurements, residuals};
use crate::kinematics::points::tracker_frame;
use crate::kinematics::{gripper_point, ground_point, tool_frame};
use crate::model::Model;
use crate::model::frame::{Frame, rotation_angle};
use crate::model::poses::Pose;
use nalgebra::{DVector, Matrix3, Vector3};
use serde::Serialize;

/// The paper's transducer indices (eq. 7, 8).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TransducerErrors {
    /// E_T: RMS of measured − predicted readings, m.
    pub rms: f64,
    /// E_T^max: the largest |measured − predicted|, m.
    pub max: f64,
    /// Mean |measured − predicted|, m.
    pub mean_abs: f64,
    /// Smallest |measured − predicted|, m.
    pub min_abs: f64,
}

/// E_T and E_T^max of model `x` on `data`.
pub fn transducer_errors(model: &Model, x: &DVector<f64>, data: &Measurements) -> TransducerErrors {
    // Readings not taken (NaN) are not errors.
    let e: Vec<f64> = residuals(model, x, data)
        .iter()
        .copied()
        .filter(|v| !v.is_nan())
        .collect();
    let n = e.len().max(1) as f64;
    TransducerErrors {
        rms: (e.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
        max: e.iter().fold(0.0, |a: f64, v| a.max(v.abs())),
        mean_abs: e.iter().map(|v| v.abs()).sum::<f64>() / n,
        min_abs: e.iter().fold(f64::INFINITY, |a, v| a.min(v.abs())),
    }
}

/// How the estimated frames were expressed in the true ones.
#[derive(Debug, Clone, Copy, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FitMethod {
    /// Kabsch fit of the rig's points (three or more, not collinear).
    Points,
    /// Least-squares fit over the poses (too few points to fix the frame).
    Poses,
}

/// The rigid corrections `W` (world) and `X` (gripper): compare `W·M_est(q)·X` with `M_true(q)`.
#[derive(Debug, Clone, Copy)]
pub struct Alignment {
    /// World correction.
    pub world: Frame,
    /// Gripper-frame correction.
    pub gripper: Frame,
    /// How `world` was found.
    pub world_fit: FitMethod,
    /// How `gripper` was found.
    pub gripper_fit: FitMethod,
}

impl Alignment {
    /// No correction: raw comparison.
    pub fn none() -> Alignment {
        Alignment {
            world: Frame::identity(),
            gripper: Frame::identity(),
            world_fit: FitMethod::Points,
            gripper_fit: FitMethod::Points,
        }
    }
}

/// Gripper pose errors against the truth.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PoseErrors {
    /// E_Spos: RMS gripper position error, m.
    pub position_rms: f64,
    /// Largest gripper position error, m.
    pub position_max: f64,
    /// E_Srot: RMS gripper orientation error (rotation angle), rad.
    pub rotation_rms: f64,
    /// Largest gripper orientation error, rad.
    pub rotation_max: f64,
}

/// Least-squares rigid transform `T` with `T·a_i ≈ b_i` (Kabsch), if the points fix it.
pub(crate) fn kabsch(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Option<Frame> {
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    let n = a.len() as f64;
    let ca = a.iter().sum::<Vector3<f64>>() / n;
    let cb = b.iter().sum::<Vector3<f64>>() / n;
    let mut h = Matrix3::zeros();
    for (p, q) in a.iter().zip(b) {
        h += (p - ca) * (q - cb).transpose();
    }
    let svd = crate::linalg::svd(h, true, true)?;
    let sv = svd.singular_values;
    let smax = sv.max();
    // Collinear or coincident points leave a rotation free.
    let mut sorted = [sv[0], sv[1], sv[2]];
    sorted.sort_by(|x, y| y.total_cmp(x));
    if smax <= 0.0 || sorted[1] <= 1e-9 * smax {
        return None;
    }
    let (u, v_t) = (svd.u?, svd.v_t?);
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    Some(Frame { r, p: cb - r * ca })
}

/// Which frame the world is aligned on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WorldFrame {
    /// The rig's frame: a Kabsch fit of the estimated ground points onto the
    /// true ones (three or more, not collinear). The estimate's uncertainty in
    /// the nozzle positions enters the figures, as it would for a user who
    /// works in the rig's frame. For a tracker rig, the tracker's frame:
    /// `W = T_true·T_est⁻¹`.
    RigPoints,
    /// The best fit: a Kabsch fit of the gripper points' world positions over
    /// all poses. What remains is the model's own error, whatever frame is chosen.
    BestFit,
}

/// A tracker rig's world correction `W = T_true·T_est⁻¹`: the frame the
/// readings are taken in (the tracker's) plays the ground points' part.
fn tracker_world(model: &Model, est: &DVector<f64>, truth: &DVector<f64>) -> Option<Frame> {
    let (te, tt) = (tracker_frame(model, est)?, tracker_frame(model, truth)?);
    Some(tt.mul(&te.inverse()))
}

/// Expresses the estimated model in the true model's world and gripper frames.
///
/// World: as `world` says (a tracker rig's frame is the tracker's, see
/// [`WorldFrame::RigPoints`]); with fewer than three usable ground points the
/// rig frame is undefined and the best fit is used. Gripper: Kabsch fit of the
/// gripper points when there are three non-collinear ones, else the
/// least-squares `X` over the poses.
pub fn align(
    model: &Model,
    est: &DVector<f64>,
    truth: &DVector<f64>,
    poses: &[Pose],
    world: WorldFrame,
) -> Alignment {
    let nb = model.rig.ground.len();
    let ng = model.rig.gripper.len();
    let b_est: Vec<_> = (0..nb).map(|i| ground_point(model, est, i)).collect();
    let b_true: Vec<_> = (0..nb).map(|i| ground_point(model, truth, i)).collect();
    let rig_fit = match world {
        WorldFrame::RigPoints => {
            tracker_world(model, est, truth).or_else(|| kabsch(&b_est, &b_true))
        }
        WorldFrame::BestFit => None,
    };
    let (world, world_fit) = match rig_fit {
        Some(w) => (w, FitMethod::Points),
        None => {
            // Gripper points' world positions do not depend on the gripper gauge.
            let (mut pe, mut pt) = (Vec::new(), Vec::new());
            for q in poses {
                let (fe, ft) = (tool_frame(model, est, q), tool_frame(model, truth, q));
                for k in 0..ng {
                    pe.push(fe.point(&gripper_point(model, est, k)));
                    pt.push(ft.point(&gripper_point(model, truth, k)));
                }
            }
            (
                kabsch(&pe, &pt).unwrap_or(Frame::identity()),
                FitMethod::Poses,
            )
        }
    };
    let g_est: Vec<_> = (0..ng).map(|k| gripper_point(model, est, k)).collect();
    let g_true: Vec<_> = (0..ng).map(|k| gripper_point(model, truth, k)).collect();
    // G_est = X·G_true, so X maps the true points onto the estimated ones.
    let (gripper, gripper_fit) = match kabsch(&g_true, &g_est) {
        Some(x) => (x, FitMethod::Points),
        None => (
            pose_fit_gripper(model, est, truth, poses, &world),
            FitMethod::Poses,
        ),
    };
    Alignment {
        world,
        gripper,
        world_fit,
        gripper_fit,
    }
}

/// `X` minimising Σ‖W·M_est(q)·X − M_true(q)‖ over the poses: the chordal mean
/// rotation and the mean translation.
fn pose_fit_gripper(
    model: &Model,
    est: &DVector<f64>,
    truth: &DVector<f64>,
    poses: &[Pose],
    w: &Frame,
) -> Frame {
    let mut m = Matrix3::zeros();
    let mut t = Vector3::zeros();
    for q in poses {
        let fe = w.mul(&tool_frame(model, est, q));
        let ft = tool_frame(model, truth, q);
        m += fe.r.transpose() * ft.r;
        t += fe.r.transpose() * (ft.p - fe.p);
    }
    let svd = crate::linalg::svd(m, true, true);
    let r = match svd.map(|s| (s.u, s.v_t)) {
        Some((Some(u), Some(v_t))) => {
            let d = (u * v_t).determinant().signum();
            u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t
        }
        _ => Matrix3::identity(),
    };
    Frame {
        r,
        p: t / poses.len().max(1) as f64,
    }
}

/// Gripper pose errors of `W·M_est(q)·X` against `M_true(q)` over `poses`.
pub fn pose_errors(
    model: &Model,
    est: &DVector<f64>,
    truth: &DVector<f64>,
    poses: &[Pose],
    a: &Alignment,
) -> PoseErrors {
    let (mut p2, mut pmax, mut r2, mut rmax) = (0.0, 0.0f64, 0.0, 0.0f64);
    for q in poses {
        let fe = a.world.mul(&tool_frame(model, est, q)).mul(&a.gripper);
        let ft = tool_frame(model, truth, q);
        let dp = (fe.p - ft.p).norm();
        let dr = rotation_angle(&(ft.r.transpose() * fe.r));
        p2 += dp * dp;
        r2 += dr * dr;
        pmax = pmax.max(dp);
        rmax = rmax.max(dr);
    }
    let n = poses.len().max(1) as f64;
    PoseErrors {
        position_rms: (p2 / n).sqrt(),
        position_max: pmax,
        rotation_rms: (r2 / n).sqrt(),
        rotation_max: rmax,
    }
}
