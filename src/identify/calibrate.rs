//! The calibration job: split the measured poses into calibration and control
//! sets, choose the identifiable subset on the calibration set, identify with
//! each requested algorithm, and evaluate before and after.
//!
//! It sees only the nominal model and readings; the truth, when a simulation
//! provides it, is passed separately and used for the pose errors alone.

use crate::error::{Error, Result};
use crate::identify::ekf::{self, EkfOptions};
use crate::identify::evaluate::{self, PoseErrors, TransducerErrors, WorldFrame};
use crate::identify::identifiability::{self, Analysis, Priority};
use crate::identify::{self, Data, Estimate, Options, Summary};
use crate::model::Model;
use crate::model::poses::Pose;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// An estimator a calibration can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Newton–Raphson (Gauss–Newton).
    Nr,
    /// Iterated extended Kalman filter.
    Ekf,
    /// Plain one-pass extended Kalman filter.
    Ekf1,
}

impl Method {
    /// Parses `nr`, `ekf` or `ekf1`.
    pub fn parse(s: &str) -> Result<Method> {
        match s {
            "nr" => Ok(Method::Nr),
            "ekf" => Ok(Method::Ekf),
            "ekf1" => Ok(Method::Ekf1),
            _ => Err(Error::input(format!(
                "algorithm `{s}`: expected nr (Newton–Raphson), ekf (iterated EKF) or ekf1 (one-pass EKF)"
            ))),
        }
    }

    /// The short label used in tables.
    pub fn label(self) -> &'static str {
        match self {
            Method::Nr => "N-R",
            Method::Ekf => "K",
            Method::Ekf1 => "K (1 pass)",
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Calibration-set sizes; each split uses the first `n` measured poses to
    /// calibrate and the rest as the control set.
    pub splits: Vec<usize>,
    /// Estimators.
    pub methods: Vec<Method>,
    /// Priority order for the identifiable subset.
    pub priority: String,
    /// Relative rank tolerance.
    pub rtol: f64,
    /// Prior standard deviation of every parameter, for the EKF.
    pub prior_sigma: DVector<f64>,
    /// Reading noise σ the EKF assumes, m.
    pub noise_sigma: f64,
    /// Newton–Raphson settings.
    pub nr: Options,
}

/// The result of one estimator on one split.
#[derive(Debug, Clone, Serialize)]
pub struct Run {
    /// Estimator.
    pub method: Method,
    /// E_T and E_T^max after calibration, on the calibration set.
    pub calibration: TransducerErrors,
    /// The same on the control set, if there is one.
    pub control: Option<TransducerErrors>,
    /// RMS residual of each sensor after calibration, on the calibration set, m.
    pub per_sensor: Vec<f64>,
    /// The solver's summary.
    pub summary: Summary,
    /// Estimated parameters (subset) with their standard deviations.
    pub parameters: Vec<ParameterRow>,
    /// Pose errors against the truth, when known.
    pub truth: Option<TruthErrors>,
    /// The full estimated parameter vector.
    #[serde(skip)]
    pub estimate: Estimate,
}

/// One estimated parameter.
#[derive(Debug, Clone, Serialize)]
pub struct ParameterRow {
    /// Name.
    pub name: String,
    /// Nominal value (SI).
    pub nominal: f64,
    /// Estimate (SI).
    pub estimate: f64,
    /// Standard deviation (SI).
    pub sigma: f64,
}

/// Gripper pose errors against the truth over all measured poses.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TruthErrors {
    /// Before calibration (nominal model), raw frames.
    pub before_raw: PoseErrors,
    /// After calibration, raw frames (the gauge shows here).
    pub after_raw: PoseErrors,
    /// Before calibration, expressed in the true frames, world on the rig's points.
    pub before_rig_frame: PoseErrors,
    /// After calibration, expressed in the true frames, world on the rig's points.
    pub after_rig_frame: PoseErrors,
    /// Before calibration, world and gripper frames best-fitted: E_Spos, E_Srot.
    pub before_aligned: PoseErrors,
    /// After calibration, world and gripper frames best-fitted: E_Spos, E_Srot.
    pub after_aligned: PoseErrors,
}

/// One calibration/control split.
#[derive(Debug, Clone, Serialize)]
pub struct Split {
    /// Calibration poses.
    pub calibration_poses: usize,
    /// Control poses.
    pub control_poses: usize,
    /// The nominal model's E_T and E_T^max on the calibration set.
    pub before_calibration: TransducerErrors,
    /// The same on the control set.
    pub before_control: Option<TransducerErrors>,
    /// RMS residual of each sensor before calibration, on the calibration set, m.
    pub before_per_sensor: Vec<f64>,
    /// Identifiability on the calibration set.
    pub identifiability: Analysis,
    /// One entry per estimator.
    pub runs: Vec<Run>,
}

/// Runs every split and estimator of `plan` on the measured poses.
pub fn calibrate(
    model: &Model,
    poses: &[Pose],
    readings: &[f64],
    plan: &Plan,
    truth: Option<&DVector<f64>>,
) -> Result<Vec<Split>> {
    let n = model.n_sensors();
    Data { poses, readings }.validate(model)?;
    let mut out = Vec::new();
    for &n_cal in &plan.splits {
        if n_cal == 0 || n_cal > poses.len() {
            return Err(Error::input(format!(
                "split {n_cal}/{}: expected a calibration set of 1..={} poses (that many were measured)",
                poses.len().saturating_sub(n_cal),
                poses.len()
            )));
        }
        let cal = Data {
            poses: &poses[..n_cal],
            readings: &readings[..n_cal * n],
        };
        let ctl = Data {
            poses: &poses[n_cal..],
            readings: &readings[n_cal * n..],
        };
        let has_ctl = !ctl.poses.is_empty();
        let nominal = model.nominal_params();
        let priority = Priority::parse(model, &plan.priority)?;
        let analysis = identifiability::analyse(model, &nominal, cal.poses, &priority, plan.rtol)?;
        let mut runs = Vec::new();
        for &method in &plan.methods {
            let est = match method {
                Method::Nr => identify::newton_raphson(model, &cal, &analysis.selected, &plan.nr)?,
                Method::Ekf | Method::Ekf1 => ekf::ekf(
                    model,
                    &cal,
                    &analysis.selected,
                    &plan.prior_sigma,
                    &EkfOptions {
                        iterated: method == Method::Ekf,
                        noise_sigma: plan.noise_sigma,
                        ..EkfOptions::default()
                    },
                )?,
            };
            let parameters = analysis
                .selected
                .iter()
                .enumerate()
                .map(|(k, &i)| ParameterRow {
                    name: model.names()[i].clone(),
                    nominal: nominal[i],
                    estimate: est.params[i],
                    sigma: est.std_dev[k],
                })
                .collect();
            let truth = truth.map(|t| {
                let errors = |x: &DVector<f64>, frame: Option<WorldFrame>| {
                    let a = frame.map_or(evaluate::Alignment::none(), |f| {
                        evaluate::align(model, x, t, poses, f)
                    });
                    evaluate::pose_errors(model, x, t, poses, &a)
                };
                let rig = Some(WorldFrame::RigPoints);
                let best = Some(WorldFrame::BestFit);
                TruthErrors {
                    before_raw: errors(&nominal, None),
                    after_raw: errors(&est.params, None),
                    before_rig_frame: errors(&nominal, rig),
                    after_rig_frame: errors(&est.params, rig),
                    before_aligned: errors(&nominal, best),
                    after_aligned: errors(&est.params, best),
                }
            });
            runs.push(Run {
                method,
                calibration: evaluate::transducer_errors(model, &est.params, &cal),
                per_sensor: per_sensor_rms(model, &est.params, &cal),
                control: has_ctl.then(|| evaluate::transducer_errors(model, &est.params, &ctl)),
                summary: est.summary.clone(),
                parameters,
                truth,
                estimate: est,
            });
        }
        out.push(Split {
            calibration_poses: n_cal,
            control_poses: ctl.poses.len(),
            before_calibration: evaluate::transducer_errors(model, &nominal, &cal),
            before_control: has_ctl.then(|| evaluate::transducer_errors(model, &nominal, &ctl)),
            before_per_sensor: per_sensor_rms(model, &nominal, &cal),
            identifiability: analysis,
            runs,
        });
    }
    Ok(out)
}

/// RMS residual of each sensor over `data`, m.
fn per_sensor_rms(model: &Model, x: &DVector<f64>, data: &Data) -> Vec<f64> {
    let n = model.n_sensors();
    let e = identify::residuals(model, x, data);
    (0..n)
        .map(|i| {
            let (s, c) = e
                .iter()
                .skip(i)
                .step_by(n)
                .fold((0.0, 0usize), |(s, c), v| (s + v * v, c + 1));
            (s / c.max(1) as f64).sqrt()
        })
        .collect()
}
