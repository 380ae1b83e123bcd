//! The calibration job: split the measured poses into calibration and control
//! sets, choose on the calibration set the subset to estimate (the
//! structural analysis, then the selection by the noise:
//! [`Selection`]), identify with each requested estimator
//! (through `identify::estimate`, as the front door does), and evaluate
//! before and after.
//!
//! It sees only the nominal model and readings; the truth, when a simulation
//! provides it, is passed separately and used for the pose errors alone.

use crate::error::{Error, Result};
use crate::identify::compliance::{self, JointCompliance};
use crate::identify::evaluate::{self, PoseErrors, TransducerErrors, WorldFrame};
use crate::identify::gauge;
use crate::identify::identifiability::{self, Analysis, Priority};
use crate::identify::probe;
use crate::identify::screen;
use crate::identify::selection::{self, Selection};
use crate::identify::{
    self, Estimate, Estimator, Measurements, NewtonOptions, ParameterRow, Settings, Summary,
};
use crate::model::poses::Pose;
use crate::model::{Model, ParamLayout, calibrated};
use nalgebra::DVector;
use serde::Serialize;

/// What a calibration runs: the calibration/control splits, the estimators,
/// and the settings they share (those of [`Settings`] but the estimator).
/// The default: one split of every pose, Newton–Raphson, the defaults of [`Settings`].
#[derive(Debug, Clone)]
pub struct CalibrationSpec {
    /// Calibration-set sizes; each split uses the first `n` measured poses to
    /// calibrate and the rest as the control set. Empty: one split, every pose
    /// calibrates.
    pub splits: Vec<usize>,
    /// Estimators, each run on every split.
    pub estimators: Vec<Estimator>,
    /// Priority order for the identifiable subset.
    pub priority: Priority,
    /// Relative rank tolerance.
    pub rtol: f64,
    /// Newton–Raphson's settings.
    pub newton: NewtonOptions,
    /// σ of one reading, m, for the selection and the EKFs (`None`: a
    /// pilot fit's residual σ; see [`Settings::noise_sigma`]).
    pub noise_sigma: Option<f64>,
    /// Prior standard deviation of every parameter, for the selection and the
    /// EKFs (`None`: [`identify::ekf::default_prior`]).
    pub prior_sigma: Option<DVector<f64>>,
    /// Estimate a scale (gain) per sensor as well ([`Model::with_sensor_gain`]):
    /// the model is extended, and the prior (if given for the model without
    /// gains) with the default gain prior.
    pub sensor_gain: bool,
    /// Estimate a compliance per joint as well ([`Model::with_joint_compliance`]),
    /// the prior extended likewise.
    pub joint_compliance: bool,
}

impl Default for CalibrationSpec {
    fn default() -> Self {
        let s = Settings::default();
        CalibrationSpec {
            splits: Vec::new(),
            estimators: vec![s.estimator],
            priority: s.priority,
            rtol: s.rtol,
            newton: s.newton,
            noise_sigma: s.noise_sigma,
            prior_sigma: s.prior_sigma,
            sensor_gain: false,
            joint_compliance: false,
        }
    }
}

impl CalibrationSpec {
    /// The settings of one of its estimators.
    pub(crate) fn settings(&self, estimator: Estimator) -> Settings {
        Settings {
            estimator,
            priority: self.priority.clone(),
            rtol: self.rtol,
            newton: self.newton,
            noise_sigma: self.noise_sigma,
            prior_sigma: self.prior_sigma.clone(),
        }
    }
}

/// The result of one estimator on one split.
#[derive(Debug, Clone, Serialize)]
pub struct Run {
    /// Estimator.
    pub method: Estimator,
    /// E_T and E_T^max after calibration, on the calibration set.
    pub calibration: TransducerErrors,
    /// The same on the control set, if there is one.
    pub control: Option<TransducerErrors>,
    /// RMS residual of each sensor after calibration, on the calibration set, m.
    pub per_sensor: Vec<f64>,
    /// The solver's summary.
    pub summary: Summary,
    /// Every parameter in vector order: estimate, σ where estimated, prior,
    /// predicted σ and status (the split's selection).
    pub parameters: Vec<ParameterRow>,
    /// The identified joint compliances and stiffnesses, when the model has them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub joint_compliance: Vec<JointCompliance>,
    /// Pose errors against the truth, when known.
    pub truth: Option<TruthErrors>,
    /// A tracker rig's reflectors as a frame on the gripper, against the
    /// nominal ones, with σ ([`probe::of`]): a 6-D reading's probe pose on the tool.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reflector_frame: Option<probe::ReflectorFrame>,
    /// The minimum-deviation gauge of the exported robot over the calibration
    /// poses (`None`: they do not fix it, and the identifier's frames are exported).
    #[serde(skip)]
    pub gauge: Option<gauge::Gauge>,
    /// The full estimated parameter vector.
    #[serde(skip)]
    pub estimate: Estimate,
}

/// Gripper pose errors against the truth over all measured poses.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TruthErrors {
    /// Before calibration (nominal model; a tracker registered on its
    /// readings), raw frames.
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
    /// The nominal model's E_T and E_T^max on the calibration set (a
    /// tracker's pose registered on its readings: where the estimators start).
    pub before_calibration: TransducerErrors,
    /// The same on the control set.
    pub before_control: Option<TransducerErrors>,
    /// The nominal robot's E_T on the calibration set with the frames the
    /// readings cannot see (a tracker's pose and reflectors) fitted on it
    /// (`screen::frames_fitted`): the before that measures the robot. Absent
    /// for a wire rig, whose nozzle holes are given in the robot's frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub before_fitted_calibration: Option<TransducerErrors>,
    /// The same frames, fitted on the calibration set, on the control set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub before_fitted_control: Option<TransducerErrors>,
    /// RMS residual of each sensor before calibration, on the calibration set, m.
    pub before_per_sensor: Vec<f64>,
    /// Identifiability on the calibration set (structural: rank, gauge).
    pub identifiability: Analysis,
    /// What was estimated and what held, and why: the reading σ, every
    /// parameter's prior, predicted σ and status.
    pub selection: Selection,
    /// One entry per estimator.
    pub runs: Vec<Run>,
}

/// Runs every split and estimator of `spec` on the measured poses.
pub fn calibrate(
    model: &Model,
    poses: &[Pose],
    readings: &[f64],
    spec: &CalibrationSpec,
    truth: Option<&DVector<f64>>,
) -> Result<Vec<Split>> {
    let wanted = ParamLayout {
        sensor_gain: model.layout.sensor_gain || spec.sensor_gain,
        joint_compliance: model.layout.joint_compliance || spec.joint_compliance,
        ..model.layout
    };
    if wanted != model.layout {
        let extended = model.clone().with_extensions(&wanted);
        let prior = identify::ekf::default_prior(&extended);
        // The extensions come after the model's parameters and after each
        // other (gains, then compliances): a vector of the model's own
        // layout takes its entries to their new places.
        let place = |v: &DVector<f64>, fill: &dyn Fn(usize) -> f64| {
            DVector::from_fn(extended.n_params(), |i, _| {
                match model.index_of(&extended.names()[i]) {
                    Some(k) if k < v.len() => v[k],
                    _ => fill(i),
                }
            })
        };
        let spec = CalibrationSpec {
            prior_sigma: spec.prior_sigma.as_ref().map(|p| place(p, &|i| prior[i])),
            ..spec.clone()
        };
        // The pose errors read only the robot and the ground points, never
        // a gain or a compliance.
        let truth = truth.map(|t| place(t, &|_| 0.0));
        return calibrate(&extended, poses, readings, &spec, truth.as_ref());
    }
    let n = model.n_readings();
    Measurements { poses, readings }.validate(model)?;
    let all = [poses.len()];
    let splits = if spec.splits.is_empty() {
        &all[..]
    } else {
        &spec.splits[..]
    };
    let mut out = Vec::new();
    for &n_cal in splits {
        if n_cal == 0 || n_cal > poses.len() {
            return Err(Error::input(format!(
                "split {n_cal}/{}: expected a calibration set of 1..={} poses (that many were measured)",
                poses.len().saturating_sub(n_cal),
                poses.len()
            )));
        }
        let cal = Measurements {
            poses: &poses[..n_cal],
            readings: &readings[..n_cal * n],
        };
        let ctl = Measurements {
            poses: &poses[n_cal..],
            readings: &readings[n_cal * n..],
        };
        let has_ctl = !ctl.poses.is_empty();
        // The nominal model, a tracker registered on the calibration set.
        let nominal = selection::start(model, &cal);
        let analysis =
            identifiability::analyse(model, &nominal, cal.poses, &spec.priority, spec.rtol)?;
        // As many readings as parameters fit exactly: a zero residual that says nothing.
        if cal.readings.len() <= analysis.selected.len() {
            return Err(Error::unidentifiable(format!(
                "split {n_cal}: the calibration set's {} readings ({n_cal} poses × {n} sensors) are no more than the {} identified parameters, so the fit would be exact and prove nothing; use more calibration poses (several times more readings than the model's {} parameters)",
                cal.readings.len(),
                analysis.selected.len(),
                model.names().len()
            )));
        }
        let settings = spec.settings(Estimator::NewtonRaphson);
        let (selection, pilot) = selection::select(
            model,
            &nominal,
            &cal,
            &analysis,
            &settings.prior(model),
            settings.noise_sigma,
            &settings.newton,
        )?;
        let mut runs = Vec::new();
        for &method in &spec.estimators {
            let est = identify::estimate(
                model,
                &nominal,
                &cal,
                &selection,
                pilot.clone(),
                &spec.settings(method),
            )?;
            let parameters = est.parameters(model, &selection);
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
                joint_compliance: compliance::identified(model, &est),
                truth,
                reflector_frame: probe::of(model, &est),
                gauge: gauge::minimum_deviation(
                    &calibrated::robot(model, &est.params),
                    &model.robot,
                    cal.poses,
                )
                .ok(),
                estimate: est,
            });
        }
        let fitted = screen::frames_fitted(model, &cal);
        out.push(Split {
            calibration_poses: n_cal,
            control_poses: ctl.poses.len(),
            before_calibration: evaluate::transducer_errors(model, &nominal, &cal),
            before_control: has_ctl.then(|| evaluate::transducer_errors(model, &nominal, &ctl)),
            before_fitted_calibration: fitted
                .as_ref()
                .map(|x| evaluate::transducer_errors(model, x, &cal)),
            before_fitted_control: fitted
                .as_ref()
                .filter(|_| has_ctl)
                .map(|x| evaluate::transducer_errors(model, x, &ctl)),
            before_per_sensor: per_sensor_rms(model, &nominal, &cal),
            identifiability: analysis,
            selection,
            runs,
        });
    }
    Ok(out)
}

/// RMS residual of each sensor over `data`, m.
fn per_sensor_rms(model: &Model, x: &DVector<f64>, data: &Measurements) -> Vec<f64> {
    let n = model.n_readings();
    let e = identify::residuals(model, x, data);
    (0..n)
        .map(|i| {
            let (s, c) = e
                .iter()
                .skip(i)
                .step_by(n)
                .filter(|v| !v.is_nan())
                .fold((0.0, 0usize), |(s, c), v| (s + v * v, c + 1));
            (s / c.max(1) as f64).sqrt()
        })
        .collect()
}
