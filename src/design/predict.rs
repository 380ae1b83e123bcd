//! Predicted accuracy after calibration, from the nominal model alone: the
//! first-order covariance of the identified subset and its propagation to the
//! gripper pose after the evaluation's gauge alignment (docs/prediction.md).
//!
//! Noise: per visit, every reading gets the sensors' repeatability,
//! quantisation and compensation residual; the joints' repeatability and
//! lost motion (a ±half-band offset of random sign) move the gripper and so
//! every reading of the visit together, through the joint Jacobian (a
//! prismatic joint's figures are metres, a revolute one's radians). The
//! estimator is unweighted least squares on the identifiable subset, so the
//! covariance is the sandwich `(JᵀJ)⁻¹ JᵀΣJ (JᵀJ)⁻¹`.

use crate::bench::PhysicsConfig;
use crate::error::{Error, Result};
use crate::identify::{self, Settings};
use crate::kinematics::{
    gripper_point, pose_jacobian, pose_joint_jacobian, reading_jacobian, reading_joint_jacobian,
    tool_frame,
};
use crate::model::poses::Pose;
use crate::model::rig::SensorHardware;
use crate::model::{JointKind, Model, ROBOT_PARAMS};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3};
use serde::Serialize;

/// The noise a prediction assumes, one standard deviation unless said
/// otherwise. The per-joint figures hold one value per joint of the model
/// predicted (refused otherwise): rad for a revolute joint, m for a
/// prismatic one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseBudget {
    /// Sensor repeatability per reading, m.
    pub reading_sigma: f64,
    /// Encoder resolution, m (uniform rounding: variance res²/12).
    pub resolution: f64,
    /// What the sensors' curve compensation leaves, per reading, m.
    pub compensation_residual: f64,
    /// Joint repeatability per joint, rad (m for a prismatic joint).
    pub joint_sigma: Vec<f64>,
    /// Lost motion per joint (dead band width), rad (m for a prismatic
    /// joint): an offset of ±half of it.
    pub lost_motion: Vec<f64>,
}

impl NoiseBudget {
    /// The bench's noise for this hardware and physics (none in ideal mode),
    /// with `compensation_residual` (m) for the sensor curves: the joint
    /// figures are the physics' per-joint vectors, of its robot's length.
    pub fn from_bench(
        hw: &SensorHardware,
        physics: &PhysicsConfig,
        compensation_residual: f64,
    ) -> NoiseBudget {
        if physics.ideal {
            return NoiseBudget {
                reading_sigma: 0.0,
                resolution: 0.0,
                compensation_residual: 0.0,
                joint_sigma: vec![0.0; physics.joint_repeatability.len()],
                lost_motion: vec![0.0; physics.lost_motion.len()],
            };
        }
        NoiseBudget {
            reading_sigma: hw.repeatability,
            resolution: hw.resolution(),
            compensation_residual,
            joint_sigma: physics.joint_repeatability.clone(),
            lost_motion: physics.lost_motion.clone(),
        }
    }

    /// Checks every figure is finite and non-negative, and that the
    /// per-joint figures hold one value per joint of `model`'s robot.
    pub(crate) fn validate(&self, model: &Model) -> Result<()> {
        let n = model.n_joints();
        for (key, v) in [
            ("joint_sigma", &self.joint_sigma),
            ("lost_motion", &self.lost_motion),
        ] {
            if v.len() != n {
                return Err(Error::input(format!(
                    "noise budget: {key}: expected {n} values (one per joint of robot `{}`), found {}",
                    model.robot.name,
                    v.len()
                )));
            }
        }
        let scalars = [
            ("reading_sigma", self.reading_sigma),
            ("resolution", self.resolution),
            ("compensation_residual", self.compensation_residual),
        ];
        let joints = self.joint_sigma.iter().chain(&self.lost_motion);
        if scalars.iter().any(|(_, v)| !(v.is_finite() && *v >= 0.0))
            || joints.clone().any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(Error::input(format!(
                "noise budget: expected finite non-negative figures, found {self:?}"
            )));
        }
        // A reading's σ of a metre, or a joint's of a radian, is a unit slip:
        // its square would drown every figure (and overflow past 1e154).
        if scalars.iter().any(|(_, v)| *v > 1.0) || joints.clone().any(|v| *v > 1.0) {
            return Err(Error::input(format!(
                "noise budget: expected reading figures of at most 1 m and joint ones of at most 1 rad (1 m for a prismatic joint), found {self:?}"
            )));
        }
        Ok(())
    }

    /// Variance of one reading's own noise, m².
    pub(crate) fn reading_variance(&self) -> f64 {
        self.reading_sigma.powi(2)
            + self.resolution.powi(2) / 12.0
            + self.compensation_residual.powi(2)
    }

    /// Variance of each joint's offset at a visit, rad² (m² for a prismatic joint).
    pub(crate) fn joint_variance(&self) -> Vec<f64> {
        self.joint_sigma
            .iter()
            .zip(&self.lost_motion)
            .map(|(s, l)| s.powi(2) + (l / 2.0).powi(2))
            .collect()
    }
}

/// Predicted figures over a pose set (m, rad).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SetPrediction {
    /// Poses in the set.
    pub poses: usize,
    /// E_T: RMS reading residual after calibration, m.
    pub e_t: f64,
    /// E_Spos: RMS gripper position error after calibration and alignment
    /// (the model's error at the commanded joints, as the evaluation compares), m.
    pub e_spos: f64,
    /// E_Srot: the same for orientation, rad.
    pub e_srot: f64,
    /// E_Spos with the robot's own scatter at a visit added, m.
    pub e_spos_floor: f64,
    /// E_Srot with the robot's own scatter at a visit added, rad.
    pub e_srot_floor: f64,
}

/// Predicted errors at one joint vector (m, rad).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PointPrediction {
    /// RMS position error of the calibrated model, m.
    pub position: f64,
    /// RMS orientation error of the calibrated model, rad.
    pub rotation: f64,
    /// RMS position scatter of the robot itself (the floor), m.
    pub floor_position: f64,
    /// RMS orientation scatter of the robot itself, rad.
    pub floor_rotation: f64,
}

/// Systematic reading errors of the visits (bench minus model, m; see
/// [`crate::design::systematic`]): they bias the estimate by
/// `(JᵀJ)⁻¹ Σ J_kᵀ b_k` instead of scattering it.
#[derive(Debug, Clone, Default)]
pub struct Bias {
    /// Per calibration pose, every sensor's reading error (empty: none).
    pub calibration: Vec<DVector<f64>>,
    /// Per control pose (empty: none).
    pub control: Vec<DVector<f64>>,
    /// Whether these errors hold the lost motion (its sign known from the
    /// visit order): it then leaves the readings' noise, and stays in the floor.
    pub lost_motion: bool,
}

impl Bias {
    /// Checks there is one error per sensor for every pose of each set (or none).
    fn validate(&self, m: usize, n_cal: usize, n_ctl: usize) -> Result<()> {
        for (what, b, n) in [
            ("calibration", &self.calibration, n_cal),
            ("control", &self.control, n_ctl),
        ] {
            if !b.is_empty() && (b.len() != n || b.iter().any(|v| v.len() != m)) {
                return Err(Error::input(format!(
                    "prediction: expected a {what} bias of {m} readings for each of {n} poses, found {} poses",
                    b.len()
                )));
            }
        }
        Ok(())
    }
}

/// A prediction for one rig, pose set and noise budget: its figures through
/// methods ([`Prediction::calibration`], …), the maps it derives them from
/// inside.
#[derive(Debug, Clone)]
pub struct Prediction {
    /// The estimated subset (parameter indices), as the identifier chooses
    /// it: the structural one less what the noise holds ([`Selection`](crate::identify::Selection)).
    pub(crate) subset: Vec<usize>,
    /// The parameters held as weak: nominal in the estimate, off by their
    /// prior σ in the truth, which the estimate absorbs.
    pub(crate) held: Vec<usize>,
    /// `subset` then `held`: the parameters whose errors the maps act on.
    columns: Vec<usize>,
    /// Covariance of the errors of `subset` then `held` (m, rad).
    pub(crate) covariance: DMatrix<f64>,
    /// The figures on the calibration set.
    pub(crate) calibration: SetPrediction,
    /// The figures on the control set, if there is one.
    pub(crate) control: Option<SetPrediction>,
    /// The estimate's systematic error from the [`Bias`], `subset` then `held` order (m, rad).
    pub(crate) shift: DVector<f64>,
    /// A factor `F` with `F·Fᵀ = covariance`.
    factor: DMatrix<f64>,
    /// World-alignment twist (ω; v) as a linear map of the subset's error (6 × s).
    world: DMatrix<f64>,
    /// Gripper-alignment twist (ω; v), gripper frame, likewise.
    gripper: DMatrix<f64>,
    /// Joint offset covariance (diagonal), one per joint, rad² (m² for a prismatic joint).
    joint_variance: Vec<f64>,
}

/// Cross-product matrix `[p]×`.
fn skew(p: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -p.z, p.y, p.z, 0.0, -p.x, -p.y, p.x, 0.0)
}

/// Predicts the accuracy of calibrating `model` on `calibration` poses, and
/// on `control` poses if any, with `budget` as the noise; `settings` choose
/// the subset as [`identify::identify`] does. Alignment is the evaluation's
/// best fit over all poses (calibration then control).
pub fn predict(
    model: &Model,
    calibration: &[Pose],
    control: &[Pose],
    budget: &NoiseBudget,
    settings: &Settings,
) -> Result<Prediction> {
    predict_biased(
        model,
        calibration,
        control,
        budget,
        settings,
        &Bias::default(),
    )
}

/// As [`predict`], with the visits' systematic reading errors `bias` added
/// to the noise: each figure's mean square gains the bias's share.
pub fn predict_biased(
    model: &Model,
    calibration: &[Pose],
    control: &[Pose],
    budget: &NoiseBudget,
    settings: &Settings,
    bias: &Bias,
) -> Result<Prediction> {
    budget.validate(model)?;
    if model.layout.tracker {
        // Its noise budget and bias are the wire sensors' (one reading per sensor).
        return Err(Error::input(
            "prediction: a laser tracker's rig is not predicted (predict models draw-wire sensors' readings); run the scenario instead",
        ));
    }
    bias.validate(model.n_sensors(), calibration.len(), control.len())?;
    let analysis = identify::identifiable(model, calibration, settings)?;
    let structural = analysis.selected.clone();
    more_readings_than_parameters(model, calibration, &structural)?;
    let x = model.nominal_params();
    let rv = budget.reading_variance();
    let jv = budget.joint_variance();
    // Lost motion in the bias is no longer noise (the floor keeps it).
    let noise_jv: Vec<f64> = if bias.lost_motion {
        budget.joint_sigma.iter().map(|s| s.powi(2)).collect()
    } else {
        jv.clone()
    };
    let m = model.n_sensors();
    // Per pose: every parameter's reading Jacobian and the readings' covariance.
    let blocks = |poses: &[Pose]| -> Vec<(DMatrix<f64>, DMatrix<f64>)> {
        poses
            .iter()
            .map(|q| {
                let (_, jac) = reading_jacobian(model, &x, q);
                (jac, reading_covariance(model, &x, q, rv, &noise_jv))
            })
            .collect()
    };
    let cal = blocks(calibration);
    let n_cal = (calibration.len() * m) as f64;
    // The selection as the identifier makes it: the reading σ given, else
    // the residual σ its pilot fit of the structural subset would see.
    let pilot = Fit::of(&cal, &structural, &[], &[], &bias.calibration)?;
    let noise = match settings.noise_sigma {
        Some(s) => s,
        None => (pilot.e_t_squared() / (n_cal - structural.len() as f64).max(1.0)).sqrt(),
    };
    let prior = settings.prior(model);
    let (subset, held) = identify::selection::by_noise(&structural, &pilot.normal, &prior, noise);
    let prior_h: Vec<f64> = held.iter().map(|&i| prior[i]).collect();
    let fit = Fit::of(&cal, &subset, &held, &prior_h, &bias.calibration)?;
    let e_t_cal = (fit.e_t_squared() / n_cal).sqrt();
    // The errors of the estimated parameters, then of the held ones.
    let columns: Vec<usize> = subset.iter().chain(&held).copied().collect();
    let covariance = fit.covariance.clone();
    let factor = psd_factor(&covariance);
    let all: Vec<Pose> = calibration.iter().chain(control).copied().collect();
    let (world, gripper) = alignment_maps(model, &x, &columns, &all);
    let ctl_blocks: Vec<(DMatrix<f64>, DMatrix<f64>)> = blocks(control)
        .into_iter()
        .map(|(j, sigma)| (j.select_columns(&columns), sigma))
        .collect();
    let ctl_left: f64 = ctl_blocks
        .iter()
        .zip(&bias.control)
        .map(|((js, _), b)| (b - js * &fit.shift).norm_squared())
        .sum();
    let mut p = Prediction {
        shift: fit.shift.clone(),
        subset,
        held,
        columns,
        covariance,
        factor,
        world,
        gripper,
        joint_variance: jv,
        calibration: SetPrediction {
            poses: 0,
            e_t: 0.0,
            e_spos: 0.0,
            e_srot: 0.0,
            e_spos_floor: 0.0,
            e_srot_floor: 0.0,
        },
        control: None,
    };
    p.calibration = p.over_set(model, calibration, e_t_cal);
    if !control.is_empty() {
        let mut e2 = ctl_left;
        for (js, sigma) in ctl_blocks {
            let jf = &js * &p.factor;
            e2 += sigma.trace() + jf.norm_squared();
        }
        let e_t = (e2 / (control.len() * m) as f64).sqrt();
        p.control = Some(p.over_set(model, control, e_t));
    }
    Ok(p)
}

/// Refuses a calibration set that identifies nothing, or whose readings are
/// no more than the `structural` parameters: as the run refuses it, as many
/// readings as parameters fit exactly, and a prediction of that fit (E_Spos
/// 0) says nothing.
fn more_readings_than_parameters(
    model: &Model,
    calibration: &[Pose],
    structural: &[usize],
) -> Result<()> {
    if structural.is_empty() {
        return Err(Error::input(
            "prediction: the calibration poses identify no parameter",
        ));
    }
    let readings = calibration.len() * model.n_sensors();
    if readings <= structural.len() {
        return Err(Error::unidentifiable(format!(
            "prediction: the calibration set's {readings} readings ({} poses × {} sensors) are no more than the {} identified parameters, so the fit would be exact and prove nothing; use more calibration poses (several times more readings than the model's {} parameters)",
            calibration.len(),
            model.n_sensors(),
            structural.len(),
            model.names().len()
        )));
    }
    Ok(())
}

/// The first-order fit of the estimated `subset` over a pose set, with the
/// parameters `held` at nominal while the truth has them off by their prior
/// σ (`prior_h`), each pose's full reading Jacobian and covariance in
/// `blocks`, and the visits' systematic errors `bias` (or none).
struct Fit {
    /// `J_SᵀJ_S` of the subset.
    normal: DMatrix<f64>,
    /// Covariance of the error of `subset ++ held` (m, rad): the subset's
    /// sandwich `(JᵀJ)⁻¹JᵀΣJ(JᵀJ)⁻¹` plus what the held errors push into it
    /// (`A·P_H·Aᵀ`, `A = (J_SᵀJ_S)⁻¹J_SᵀJ_H`), and the held errors' `P_H`.
    covariance: DMatrix<f64>,
    /// The bias's shift of the subset's estimate, zero for the held.
    shift: DVector<f64>,
    /// E‖(I − H)e‖² of the calibration set: the noise's, the held errors',
    /// the bias's.
    residual: f64,
}

impl Fit {
    fn of(
        blocks: &[(DMatrix<f64>, DMatrix<f64>)],
        subset: &[usize],
        held: &[usize],
        prior_h: &[f64],
        bias: &[DVector<f64>],
    ) -> Result<Fit> {
        let (s, h) = (subset.len(), held.len());
        let mut normal = DMatrix::zeros(s, s);
        let mut meat = DMatrix::zeros(s, s);
        let mut cross = DMatrix::zeros(s, h);
        let mut held_normal = DMatrix::zeros(h, h);
        let mut trace_sigma = 0.0;
        let mut g = DVector::zeros(s);
        for (k, (jac, sigma)) in blocks.iter().enumerate() {
            let js = jac.select_columns(subset);
            let jh = jac.select_columns(held);
            normal += js.transpose() * &js;
            meat += js.transpose() * sigma * &js;
            cross += js.transpose() * &jh;
            held_normal += jh.transpose() * &jh;
            trace_sigma += sigma.trace();
            if let Some(b) = bias.get(k) {
                g += js.transpose() * b;
            }
        }
        // Scale the columns to unit norm so metres and radians condition alike.
        let scale =
            DVector::from_iterator(s, (0..s).map(|i| 1.0 / normal[(i, i)].sqrt().max(1e-300)));
        let scaled = DMatrix::from_fn(s, s, |i, j| normal[(i, j)] * scale[i] * scale[j]);
        let chol = scaled.cholesky().ok_or_else(|| {
            Error::input(
                "prediction: the identifiable subset's normal matrix is not positive definite",
            )
        })?;
        let inv_scaled = chol.inverse();
        let inv = DMatrix::from_fn(s, s, |i, j| inv_scaled[(i, j)] * scale[i] * scale[j]);
        let noise = &inv * &meat * &inv;
        let ph = DMatrix::from_diagonal(&DVector::from_iterator(h, prior_h.iter().map(|p| p * p)));
        // The estimate absorbs the held parameters' errors: ε_S = A·δ_H, ε_H = −δ_H.
        let a = &inv * &cross;
        let mut covariance = DMatrix::zeros(s + h, s + h);
        covariance
            .view_mut((0, 0), (s, s))
            .copy_from(&(&noise + &a * &ph * a.transpose()));
        let off = -(&a * &ph);
        covariance.view_mut((0, s), (s, h)).copy_from(&off);
        covariance
            .view_mut((s, 0), (h, s))
            .copy_from(&off.transpose());
        covariance.view_mut((s, s), (h, h)).copy_from(&ph);
        let covariance = (&covariance + covariance.transpose()) * 0.5;
        let shift_s = &inv * g;
        let mut shift = DVector::zeros(s + h);
        shift.rows_mut(0, s).copy_from(&shift_s);
        // What the fit leaves of the bias, ‖(I−H)b‖² = Σ‖b − J_S·shift‖².
        let left: f64 = blocks
            .iter()
            .zip(bias)
            .map(|((jac, _), b)| (b - jac.select_columns(subset) * &shift_s).norm_squared())
            .sum();
        // E‖(I−H)J_H δ_H‖² = tr(P_H·(J_HᵀJ_H − J_HᵀJ_S·A)).
        let held_left = (&ph * (&held_normal - cross.transpose() * &a)).trace();
        let residual = (trace_sigma - (&inv * &meat).trace()).max(0.0) + held_left.max(0.0) + left;
        Ok(Fit {
            normal,
            covariance,
            shift,
            residual,
        })
    }

    /// E‖(I − H)e‖² over the calibration set's readings, m².
    fn e_t_squared(&self) -> f64 {
        self.residual
    }
}

/// The readings' covariance at a visit of `q`: `rv·I` of their own noise
/// plus the joints' offsets (variances `jv`) through the readings' joint
/// Jacobian, `J_q D J_qᵀ`.
pub(crate) fn reading_covariance(
    model: &Model,
    x: &DVector<f64>,
    q: &Pose,
    rv: f64,
    jv: &[f64],
) -> DMatrix<f64> {
    let m = model.n_sensors();
    let d = DMatrix::from_diagonal(&DVector::from_row_slice(jv));
    let jq = reading_joint_jacobian(model, x, q);
    &jq * d * jq.transpose() + DMatrix::identity(m, m) * rv
}

/// A factor `F` with `F·Fᵀ = c` for a symmetric positive semi-definite `c`.
fn psd_factor(c: &DMatrix<f64>) -> DMatrix<f64> {
    // Not decomposable (not finite): an unknown factor, NaN, never a zero noise.
    let Some(e) = crate::linalg::symmetric_eigen(c.clone()) else {
        return DMatrix::from_element(c.nrows(), c.ncols(), f64::NAN);
    };
    let mut f = e.eigenvectors;
    for (j, l) in e.eigenvalues.iter().enumerate() {
        let r = l.max(0.0).sqrt();
        f.column_mut(j).scale_mut(r);
    }
    f
}

/// Adds to `out` (3 × s) the subset's columns of a point's world velocity:
/// robot parameters through the chain's twists, gripper point `k`'s own.
fn point_rows(
    model: &Model,
    subset: &[usize],
    pose_jac: &DMatrix<f64>,
    r: &Matrix3<f64>,
    g: &Vector3<f64>,
    k: usize,
) -> DMatrix<f64> {
    // A robot parameter's twist moves the point at v_origin + ω × (R g).
    let rg = r * g;
    let gk = model.layout.gripper(k);
    let mut out = DMatrix::zeros(3, subset.len());
    for (c, &i) in subset.iter().enumerate() {
        if i < ROBOT_PARAMS {
            let v = Vector3::new(pose_jac[(0, i)], pose_jac[(1, i)], pose_jac[(2, i)]);
            let w = Vector3::new(pose_jac[(3, i)], pose_jac[(4, i)], pose_jac[(5, i)]);
            out.column_mut(c).copy_from(&(v + w.cross(&rg)));
        } else if (gk..gk + 3).contains(&i) {
            out.column_mut(c).copy_from(&r.column(i - gk));
        }
    }
    out
}

/// The evaluation's alignment ([`crate::identify::evaluate::align`], best fit)
/// to first order: the world twist from the gripper points' world positions
/// over `poses`, the gripper twist from the gripper points (or, with fewer
/// than three non-collinear ones, from the poses), each a linear map of the
/// subset's error.
fn alignment_maps(
    model: &Model,
    x: &DVector<f64>,
    subset: &[usize],
    poses: &[Pose],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let s = subset.len();
    let g = gripper_points(model, x);
    let mut ptp = Matrix6::zeros();
    let mut pta = DMatrix::zeros(6, s);
    let frames: Vec<_> = poses
        .iter()
        .map(|q| (tool_frame(model, x, q), pose_jacobian(model, x, q)))
        .collect();
    for (f, pj) in &frames {
        let (a, b) = world_terms_at(model, subset, &g, f, pj);
        ptp += a;
        pta += b;
    }
    let world = solve6(&ptp, &pta);
    let gripper = match gripper_from_points(model, subset, &g) {
        Some(m) => m,
        None => {
            // The pose fit: X = mean of −Rᵀ(Δω) and −Rᵀ(Δp) of W·M_est.
            let mut acc = DMatrix::zeros(6, s);
            for (f, pj) in &frames {
                let e = tool_rows(subset, pj, &f.p, &world);
                let rt = f.r.transpose();
                let rows_w = rt * e.rows(3, 3);
                let rows_p = rt * e.rows(0, 3);
                let mut r6 = DMatrix::zeros(6, s);
                r6.rows_mut(0, 3).copy_from(&rows_w);
                r6.rows_mut(3, 3).copy_from(&rows_p);
                acc -= r6;
            }
            acc / poses.len().max(1) as f64
        }
    };
    (world, gripper)
}

/// The gripper points in the gripper frame at `x`.
pub(crate) fn gripper_points(model: &Model, x: &DVector<f64>) -> Vec<Vector3<f64>> {
    (0..model.rig.gripper.len())
        .map(|k| gripper_point(model, x, k))
        .collect()
}

/// One pose's share of the world alignment's normal equations, which
/// minimise Σ‖Δp + ω×p + v‖² over the gripper points' world positions `p`
/// (rows `[−[p]×, I]`): `(Σ rowᵀrow, −Σ rowᵀ·Δp)`, the second a linear map
/// of the subset's error (6 × 6, 6 × s). Sum them over the poses and
/// [`solve6`] gives the world twist.
pub(crate) fn world_terms(
    model: &Model,
    x: &DVector<f64>,
    subset: &[usize],
    g: &[Vector3<f64>],
    q: &Pose,
) -> (Matrix6<f64>, DMatrix<f64>) {
    let f = tool_frame(model, x, q);
    let pj = pose_jacobian(model, x, q);
    world_terms_at(model, subset, g, &f, &pj)
}

fn world_terms_at(
    model: &Model,
    subset: &[usize],
    g: &[Vector3<f64>],
    f: &crate::model::frame::Frame,
    pj: &DMatrix<f64>,
) -> (Matrix6<f64>, DMatrix<f64>) {
    let mut ptp = Matrix6::zeros();
    let mut pta = DMatrix::zeros(6, subset.len());
    for (k, gk) in g.iter().enumerate() {
        let p = f.point(gk);
        let mut row = nalgebra::Matrix3x6::zeros();
        row.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(&p)));
        row.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&Matrix3::identity());
        ptp += row.transpose() * row;
        let a = point_rows(model, subset, pj, &f.r, gk, k);
        pta -= DMatrix::from_column_slice(6, 3, (row.transpose()).as_slice()) * a;
    }
    (ptp, pta)
}

/// The gripper alignment when the gripper points fix a frame (three or
/// more, not collinear): `ω×g_k + v = δg_k` in the least-squares sense, a
/// linear map of the subset's error independent of the poses (6 × s).
/// `None` when the evaluation fits the gripper frame over the poses instead.
pub(crate) fn gripper_from_points(
    model: &Model,
    subset: &[usize],
    g: &[Vector3<f64>],
) -> Option<DMatrix<f64>> {
    if g.len() < 3 || !non_collinear(g) {
        return None;
    }
    let s = subset.len();
    let mut qtq = Matrix6::zeros();
    let mut qtd = DMatrix::zeros(6, s);
    for (k, gk) in g.iter().enumerate() {
        let mut row = nalgebra::Matrix3x6::zeros();
        row.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(gk)));
        row.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&Matrix3::identity());
        qtq += row.transpose() * row;
        let base = model.layout.gripper(k);
        let mut dg = DMatrix::zeros(3, s);
        for (c, &i) in subset.iter().enumerate() {
            if (base..base + 3).contains(&i) {
                dg[(i - base, c)] = 1.0;
            }
        }
        qtd += DMatrix::from_column_slice(6, 3, row.transpose().as_slice()) * dg;
    }
    Some(solve6(&qtq, &qtd))
}

/// Whether the points span a plane (the evaluation's Kabsch test: the
/// second singular value of their spread above 1e-9 of the first).
fn non_collinear(g: &[Vector3<f64>]) -> bool {
    let n = g.len() as f64;
    let c = g.iter().sum::<Vector3<f64>>() / n;
    let h: Matrix3<f64> = g.iter().map(|p| (p - c) * (p - c).transpose()).sum();
    let Some(eig) = crate::linalg::symmetric_eigen(h) else {
        return false;
    };
    let mut e: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    e.sort_by(|a, b| b.total_cmp(a));
    e[0] > 0.0 && e[1] > 1e-9 * e[0]
}

/// `a⁻¹·b` for a 6 × 6 normal matrix (zero where it is singular).
pub(crate) fn solve6(a: &Matrix6<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let inv = crate::linalg::pseudo_inverse(*a, 1e-12).unwrap_or(Matrix6::zeros());
    let inv = DMatrix::from_column_slice(6, 6, inv.as_slice());
    inv * b
}

/// The error of `W·M_est(q)` against the truth as a map of the subset's
/// error: rows 0..3 position, 3..6 rotation (world frame).
fn tool_rows(
    subset: &[usize],
    pose_jac: &DMatrix<f64>,
    p: &Vector3<f64>,
    world: &DMatrix<f64>,
) -> DMatrix<f64> {
    chain_rows(subset, pose_jac) + world_rows(p) * world
}

/// The chain's share of the tool error (6 × s: the robot parameters' columns).
fn chain_rows(subset: &[usize], pose_jac: &DMatrix<f64>) -> DMatrix<f64> {
    let mut e = DMatrix::zeros(6, subset.len());
    for (c, &i) in subset.iter().enumerate() {
        if i < ROBOT_PARAMS {
            e.column_mut(c).copy_from(&pose_jac.column(i));
        }
    }
    e
}

/// How the world twist (ω; v) moves a tool at `p`: the point by ω×p + v,
/// the frame's orientation by ω (rows: position, rotation).
fn world_rows(p: &Vector3<f64>) -> DMatrix<f64> {
    let mut b = DMatrix::zeros(6, 6);
    b.view_mut((0, 0), (3, 3)).copy_from(&(-skew(p)));
    b.view_mut((0, 3), (3, 3)).copy_from(&Matrix3::identity());
    b.view_mut((3, 0), (3, 3)).copy_from(&Matrix3::identity());
    b
}

/// The aligned tool error at `q` as `A + B·world` for the gripper
/// alignment `gripper` (6 × s) and any world twist map `world` (6 × s):
/// returns `(A, B)`, 6 × s and 6 × 6, rows position then rotation.
pub(crate) fn aligned_rows(
    model: &Model,
    x: &DVector<f64>,
    subset: &[usize],
    gripper: &DMatrix<f64>,
    q: &Pose,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let f = tool_frame(model, x, q);
    let pj = pose_jacobian(model, x, q);
    let mut a = chain_rows(subset, &pj);
    // The gripper twist X: position R·v, rotation R·ω.
    let rv = f.r * gripper.rows(3, 3);
    let rw = f.r * gripper.rows(0, 3);
    let mut rows_p = a.rows_mut(0, 3);
    rows_p += rv;
    let mut rows_w = a.rows_mut(3, 3);
    rows_w += rw;
    (a, world_rows(&f.p))
}

impl Prediction {
    /// The estimated subset (parameter indices), as the identifier chooses
    /// it: the structural one less what the noise holds ([`Selection`](crate::identify::Selection)).
    pub fn subset(&self) -> &[usize] {
        &self.subset
    }

    /// The parameters held as weak: nominal in the estimate, off by their
    /// prior σ in the truth, which the estimate absorbs.
    pub fn held(&self) -> &[usize] {
        &self.held
    }

    /// Covariance of the errors of [`subset`](Prediction::subset) then
    /// [`held`](Prediction::held) (m, rad).
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.covariance
    }

    /// The figures on the calibration set.
    pub fn calibration(&self) -> &SetPrediction {
        &self.calibration
    }

    /// The figures on the control set, if there is one.
    pub fn control(&self) -> Option<&SetPrediction> {
        self.control.as_ref()
    }

    /// The aligned gripper error at `q` as a linear map of the subset's error
    /// (6 × s): rows 0..3 position, 3..6 rotation, world frame.
    pub fn error_map(&self, model: &Model, q: &Pose) -> DMatrix<f64> {
        let x = model.nominal_params();
        let (a, b) = aligned_rows(model, &x, &self.columns, &self.gripper, q);
        a + b * &self.world
    }

    /// Predicted errors at joint vector `q`.
    pub fn at(&self, model: &Model, q: &Pose) -> PointPrediction {
        let map = self.error_map(model, q);
        let e = &map * &self.factor;
        let b = &map * &self.shift;
        let x = model.nominal_params();
        let jq = pose_joint_jacobian(model, &x, q);
        let (mut fp, mut fr) = (0.0, 0.0);
        for (c, v) in jq.column_iter().zip(&self.joint_variance) {
            fp += v * c.rows(0, 3).norm_squared();
            fr += v * c.rows(3, 3).norm_squared();
        }
        PointPrediction {
            position: e.rows(0, 3).norm().hypot(b.rows(0, 3).norm()),
            rotation: e.rows(3, 3).norm().hypot(b.rows(3, 3).norm()),
            floor_position: fp.sqrt(),
            floor_rotation: fr.sqrt(),
        }
    }

    /// RMS of the predicted errors over `poses` (each field the root mean
    /// square of [`Prediction::at`]'s).
    pub fn over(&self, model: &Model, poses: &[Pose]) -> PointPrediction {
        let (mut p2, mut r2, mut fp2, mut fr2) = (0.0, 0.0, 0.0, 0.0);
        for q in poses {
            let a = self.at(model, q);
            p2 += a.position.powi(2);
            r2 += a.rotation.powi(2);
            fp2 += a.floor_position.powi(2);
            fr2 += a.floor_rotation.powi(2);
        }
        let n = poses.len().max(1) as f64;
        PointPrediction {
            position: (p2 / n).sqrt(),
            rotation: (r2 / n).sqrt(),
            floor_position: (fp2 / n).sqrt(),
            floor_rotation: (fr2 / n).sqrt(),
        }
    }

    fn over_set(&self, model: &Model, poses: &[Pose], e_t: f64) -> SetPrediction {
        let o = self.over(model, poses);
        SetPrediction {
            poses: poses.len(),
            e_t,
            e_spos: o.position,
            e_srot: o.rotation,
            e_spos_floor: o.position.hypot(o.floor_position),
            e_srot_floor: o.rotation.hypot(o.floor_rotation),
        }
    }
}

/// The predicted position error over a slice of joint space: joints `a` and
/// `b` (0-based) over the rig's workspace on an `n × n` grid, the others at
/// the rig's home.
#[derive(Debug, Clone, Serialize)]
pub struct ErrorMap {
    /// The two joints swept (0-based).
    pub joints: (usize, usize),
    /// Their ranges, rad (m for a prismatic joint).
    pub ranges: ((f64, f64), (f64, f64)),
    /// Their kinds (in the JSON only when one of them is prismatic).
    #[serde(skip_serializing_if = "both_revolute")]
    pub kinds: (JointKind, JointKind),
    /// Grid points per axis.
    pub n: usize,
    /// Predicted RMS position error of the calibrated model, m, row-major
    /// (`b` slowest, `a` fastest).
    pub position: Vec<f64>,
}

/// Maps the predicted position error over joints `a` × `b` (see [`ErrorMap`]).
pub fn error_map(
    model: &Model,
    prediction: &Prediction,
    a: usize,
    b: usize,
    n: usize,
) -> Result<ErrorMap> {
    let joints = model.n_joints();
    if a >= joints || b >= joints || a == b || n < 2 {
        return Err(Error::input(format!(
            "prediction map: expected two different joints in 1..={joints} (the joints of robot `{}`) and at least 2 points per axis, found joints {} and {} with {n}",
            model.robot.name,
            a + 1,
            b + 1
        )));
    }
    let ws = &model.rig.workspace;
    let mut map = ErrorMap {
        joints: (a, b),
        ranges: (ws[a], ws[b]),
        kinds: (model.robot.joints[a].kind, model.robot.joints[b].kind),
        n,
        position: Vec::new(),
    };
    map.position = map
        .joint_vectors(&model.rig.home)
        .iter()
        .map(|q| prediction.at(model, q).position)
        .collect();
    Ok(map)
}

/// Whether both of a map's joints are revolute (its ranges are angles).
fn both_revolute(kinds: &(JointKind, JointKind)) -> bool {
    *kinds == (JointKind::Revolute, JointKind::Revolute)
}

impl ErrorMap {
    /// The map's joint vectors in its order: `home` with the two joints set.
    pub fn joint_vectors(&self, home: &Pose) -> Vec<Pose> {
        let (a, b) = self.joints;
        let n = self.n;
        let at = |r: (f64, f64), i: usize| r.0 + (r.1 - r.0) * i as f64 / (n - 1) as f64;
        let mut out = Vec::with_capacity(n * n);
        for ib in 0..n {
            for ia in 0..n {
                let mut q = *home;
                q[a] = at(self.ranges.0, ia);
                q[b] = at(self.ranges.1, ib);
                out.push(q);
            }
        }
        out
    }
}
