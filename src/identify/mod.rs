//! The identifier: identifiability, Newton–Raphson, the EKF, the evaluation
//! indices and the calibration job. It knows nominal models and readings only.
//!
//! The front door is [`identify`]: a nominal model, the commanded poses and
//! one reading per sensor at each, and [`Settings`] (defaults for all of it)
//! give an [`Identification`]: the identifiability analysis of the poses, the
//! subset the readings determine better than the prior ([`Selection`]), its
//! estimate with its covariance and the solver's [`Summary`]. Its first
//! step, [`identifiable`], is the structural analysis alone. It is what a run
//! does for each estimator, minus the calibration/control splits and the
//! evaluation ([`calibrate`] adds those).

pub mod calibrate;
pub(crate) mod compliance;
pub mod ekf;
pub mod evaluate;
pub mod gauge;
pub(crate) mod identifiability;
pub(crate) mod newton_raphson;
mod normal;
pub mod probe;
pub mod register;
pub(crate) mod screen;
pub(crate) mod selection;
pub(crate) mod weights;

pub use identifiability::{
    Analysis, Combination, DEFAULT_PRIORITY, Gauge, Group, Observability, Priority, PriorityEntry,
    RTOL, analyse, scale_columns,
};
pub use newton_raphson::{
    Estimate, Iteration, Measurements, NewtonOptions, ParameterRow, Summary, Termination,
    newton_raphson, newton_raphson_from,
};
pub(crate) use newton_raphson::{residuals, std_and_correlation};
pub use screen::{OutlierChoice, PoseResidual};
pub use selection::{Choice, HeldBy, NoiseSource, Selection, Status};

use crate::error::{Error, Result};
use crate::model::Model;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// The least reading σ the EKFs' first, sequential pass assumes for a
/// tracker's points, m: trusted below 0.1 µm, it diverged on noise-free
/// readings ([`ekf::EkfOptions::first_pass_floor`]).
pub(crate) const TRACKER_NOISE_FLOOR: f64 = 1e-7;

/// An estimator. Written `nr`, `ekf` and `ekf1` in scenario files, on the
/// command line and in `report.json`'s `method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Estimator {
    /// Newton–Raphson (the paper's term): Gauss–Newton with truncated-SVD
    /// steps and a Levenberg–Marquardt safeguard.
    #[serde(rename = "nr")]
    NewtonRaphson,
    /// The iterated extended Kalman filter: iterated updates, then passes
    /// relinearised at the last estimate.
    #[serde(rename = "ekf")]
    IteratedEkf,
    /// The plain extended Kalman filter: one pass, one linearisation per update.
    #[serde(rename = "ekf1")]
    OnePassEkf,
}

impl Estimator {
    /// The short label used in tables.
    pub fn label(self) -> &'static str {
        match self {
            Estimator::NewtonRaphson => "N-R",
            Estimator::IteratedEkf => "EKF",
            Estimator::OnePassEkf => "EKF (1 pass)",
        }
    }

    /// A description for reports.
    pub(crate) fn describe(self) -> &'static str {
        match self {
            Estimator::NewtonRaphson => {
                "Newton–Raphson (Gauss–Newton, truncated SVD, LM safeguard)"
            }
            Estimator::IteratedEkf => {
                "iterated extended Kalman filter (iterated updates, relinearised passes)"
            }
            Estimator::OnePassEkf => "extended Kalman filter (one pass)",
        }
    }

    /// The spelling of scenario files and the command line: `nr`, `ekf`, `ekf1`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Estimator::NewtonRaphson => "nr",
            Estimator::IteratedEkf => "ekf",
            Estimator::OnePassEkf => "ekf1",
        }
    }

    /// The long name a [`Summary`] is serialized with: `newton_raphson`,
    /// `iterated_ekf`, `one_pass_ekf`.
    pub(crate) fn long_name(self) -> &'static str {
        match self {
            Estimator::NewtonRaphson => "newton_raphson",
            Estimator::IteratedEkf => "iterated_ekf",
            Estimator::OnePassEkf => "one_pass_ekf",
        }
    }
}

impl std::fmt::Display for Estimator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Estimator {
    type Err = Error;

    /// Parses `nr`, `ekf` or `ekf1`.
    fn from_str(s: &str) -> Result<Estimator> {
        match s {
            "nr" => Ok(Estimator::NewtonRaphson),
            "ekf" => Ok(Estimator::IteratedEkf),
            "ekf1" => Ok(Estimator::OnePassEkf),
            _ => Err(Error::input(format!(
                "algorithm `{s}`: expected nr (Newton–Raphson), ekf (iterated EKF) or ekf1 (one-pass EKF)"
            ))),
        }
    }
}

/// How to identify.
#[derive(Debug, Clone)]
pub struct Settings {
    /// The estimator.
    pub estimator: Estimator,
    /// Which parameters the identifiable subset takes first.
    pub priority: Priority,
    /// Relative rank tolerance: `σ_i > rtol·σ_1` counts as identifiable.
    pub rtol: f64,
    /// Newton–Raphson's settings.
    pub newton: NewtonOptions,
    /// σ of one reading, m: what the selection predicts each parameter's σ
    /// with ([`Selection`]) and the EKFs assume. `None`: the residual σ of
    /// a pilot Newton–Raphson fit on the structural subset (dof-corrected),
    /// which holds the robot's own scatter as well as the sensors'.
    pub noise_sigma: Option<f64>,
    /// Prior σ of every parameter of the model, in vector order: the
    /// selection holds a parameter whose predicted σ exceeds it, and the EKFs
    /// start from it (`None`: [`ekf::default_prior`]).
    pub prior_sigma: Option<DVector<f64>>,
}

impl Default for Settings {
    /// Newton–Raphson, the default priority and rank tolerance
    /// ([`identifiability::RTOL`]), the reading σ from a pilot fit and
    /// [`ekf::default_prior`] as the prior.
    fn default() -> Self {
        Settings {
            estimator: Estimator::NewtonRaphson,
            priority: Priority::default(),
            rtol: identifiability::RTOL,
            newton: NewtonOptions::default(),
            noise_sigma: None,
            prior_sigma: None,
        }
    }
}

impl Settings {
    /// The prior σ of every parameter of `model`: the settings' or [`ekf::default_prior`].
    pub(crate) fn prior(&self, model: &Model) -> DVector<f64> {
        match &self.prior_sigma {
            Some(p) => p.clone(),
            None => ekf::default_prior(model),
        }
    }
}

/// What [`identify`] found.
#[derive(Debug, Clone)]
pub struct Identification {
    /// The identifiability analysis of the poses at the starting point: rank,
    /// named null space, the structural subset and the gauge held at nominal.
    pub analysis: Analysis,
    /// What was estimated: the structural subset less the parameters the
    /// readings determine worse than their prior, with the reading σ and
    /// every parameter's prior, predicted σ and status.
    pub selection: Selection,
    /// The estimate: the full parameter vector, the covariance and σ of the
    /// subset, and the solver's summary (iterations, why it stopped).
    pub estimate: Estimate,
    /// Every parameter by name, in vector order: nominal value, estimate,
    /// σ (estimated ones), prior, predicted σ and status.
    pub parameters: Vec<ParameterRow>,
}

/// Identifies the model's parameters from `readings` (m, pose-major, one per
/// sensor) taken at `poses` (commanded joint angles, rad): the identifiability
/// analysis of the poses chooses the structural subset, the selection holds
/// what the readings determine worse than its prior ([`Selection`]), the
/// estimator estimates the rest from the starting point (nominal; a
/// tracker's pose registered on its readings first), and the held
/// parameters stay at nominal (the gauge, and the weak directions).
pub fn identify(
    model: &Model,
    poses: &[impl AsRef<[f64]>],
    readings: &[f64],
    settings: &Settings,
) -> Result<Identification> {
    let data = Measurements { poses, readings };
    data.validate(model)?;
    let start = selection::start(model, &data);
    let analysis =
        identifiability::analyse(model, &start, poses, &settings.priority, settings.rtol)?;
    let prior = settings.prior(model);
    let (selection, pilot) = selection::select(
        model,
        &start,
        &data,
        &analysis,
        &prior,
        settings.noise_sigma,
        &settings.newton,
    )?;
    let estimate = estimate(model, &start, &data, &selection, pilot, settings)?;
    Ok(Identification {
        parameters: estimate.parameters(model, &selection),
        analysis,
        selection,
        estimate,
    })
}

/// What `poses` can identify: the identifiability analysis at nominal with
/// the settings' priority and rank tolerance (its `selected` subset is the
/// structural one [`identify`] starts its selection from). Needs no readings.
/// `poses` hold one angle per joint of the model (any joint count: see
/// [`crate::model::robot::Robot::parse_serial`]).
pub fn identifiable(
    model: &Model,
    poses: &[impl AsRef<[f64]>],
    settings: &Settings,
) -> Result<Analysis> {
    identifiability::analyse(
        model,
        &model.nominal_params(),
        poses,
        &settings.priority,
        settings.rtol,
    )
}

/// Estimates `selection`'s subset from `data` with the settings'
/// estimator, from `start`; the others stay where `start` has them. The
/// EKFs assume the selection's reading σ and the settings' prior, centred
/// on `start`. `pilot`, the selection's Newton–Raphson fit of the structural
/// subset, is the Newton–Raphson estimate when nothing was dropped.
pub(crate) fn estimate<Q: AsRef<[f64]>>(
    model: &Model,
    start: &DVector<f64>,
    data: &Measurements<Q>,
    selection: &Selection,
    pilot: Option<Estimate>,
    settings: &Settings,
) -> Result<Estimate> {
    let subset = &selection.selected;
    match settings.estimator {
        Estimator::NewtonRaphson => match pilot {
            Some(p) if p.subset == *subset => Ok(p),
            _ => newton_raphson_from(model, start, data, subset, &settings.newton),
        },
        Estimator::IteratedEkf | Estimator::OnePassEkf => {
            let defaults = ekf::EkfOptions::default();
            let options = ekf::EkfOptions {
                iterated: settings.estimator == Estimator::IteratedEkf,
                noise_sigma: selection.noise_sigma,
                // A tracker's points are read at metres from its rotation
                // errors: trusted below 0.1 µm, the first pass takes its
                // linearised readings for exact and diverges on noise-free
                // ones (measured: 1e-8 m diverges, 1e-7 m converges). The
                // later passes keep the filter's own floor (1e-9 m): at 1e-7
                // m their prior held an ideal FR3 bench 1e-10 m off its
                // readings (1e-14 m at 1e-9 m: tests/it/bench_seven.rs).
                first_pass_floor: if model.rig.tracker.is_some() {
                    TRACKER_NOISE_FLOOR
                } else {
                    defaults.first_pass_floor
                },
                ..defaults
            };
            ekf::ekf_from(model, start, data, subset, &settings.prior(model), &options)
        }
    }
}
