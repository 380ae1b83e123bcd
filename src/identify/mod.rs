//! The identifier: identifiability, Newton–Raphson, the EKF, the evaluation
//! indices and the calibration job. It knows nominal models and readings only.
//!
//! The front door is [`identify`]: a nominal model, the commanded poses and
//! one reading per sensor at each, and [`Settings`] (defaults for all of it)
//! give an [`Identification`]: the identifiability analysis of the poses, the
//! estimate of the subset it found identifiable, with its covariance and the
//! solver's [`Summary`]. Its first step, [`identifiable`], is the analysis
//! alone. It is what a run does for each estimator, minus the
//! calibration/control splits and the evaluation ([`calibrate`] adds those).

pub mod calibrate;
pub mod compliance;
pub mod ekf;
pub mod evaluate;
pub mod identifiability;
pub mod newton_raphson;
mod normal;
pub mod screen;
pub(crate) mod weights;

pub use identifiability::{Analysis, Priority};
pub use newton_raphson::*;

use crate::error::{Error, Result};
use crate::model::Model;
use crate::model::poses::Pose;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// An estimator. Written `nr`, `ekf` and `ekf1` in scenario files, on the
/// command line and in `report.json`'s `method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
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
    /// Reading noise σ the EKFs assume, m (`None`: [`Model::reading_sigma`]).
    pub noise_sigma: Option<f64>,
    /// Prior σ of every parameter of the model for the EKFs, in vector order
    /// (`None`: [`ekf::default_prior`]).
    pub prior_sigma: Option<DVector<f64>>,
}

impl Default for Settings {
    /// Newton–Raphson, the default priority and rank tolerance
    /// ([`identifiability::RTOL`]); for the EKFs, the rig's sensor
    /// repeatability as the reading noise and [`ekf::default_prior`] as the prior.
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

/// What [`identify`] found.
#[derive(Debug, Clone)]
pub struct Identification {
    /// The identifiability analysis of the poses at nominal: rank, named null
    /// space, the subset estimated and the parameters held at nominal.
    pub analysis: Analysis,
    /// The estimate: the full parameter vector, the covariance and σ of the
    /// subset, and the solver's summary (iterations, why it stopped).
    pub estimate: Estimate,
    /// The estimated parameters by name, with their nominal values and σ, in subset order.
    pub parameters: Vec<ParameterRow>,
}

/// Identifies the model's parameters from `readings` (m, pose-major, one per
/// sensor) taken at `poses` (commanded joint angles, rad): the identifiability
/// analysis of the poses at nominal chooses the subset, the estimator
/// estimates it from nominal, and the rest stays at nominal (the gauge).
pub fn identify(
    model: &Model,
    poses: &[Pose],
    readings: &[f64],
    settings: &Settings,
) -> Result<Identification> {
    let data = Measurements { poses, readings };
    data.validate(model)?;
    let analysis = identifiable(model, poses, settings)?;
    let estimate = estimate(model, &data, &analysis.selected, settings)?;
    Ok(Identification {
        parameters: estimate.parameters(model),
        analysis,
        estimate,
    })
}

/// What `poses` can identify: the identifiability analysis at nominal with
/// the settings' priority and rank tolerance (its `selected` subset is what
/// [`identify`] estimates). Needs no readings.
pub fn identifiable(model: &Model, poses: &[Pose], settings: &Settings) -> Result<Analysis> {
    identifiability::analyse(
        model,
        &model.nominal_params(),
        poses,
        &settings.priority,
        settings.rtol,
    )
}

/// Estimates the parameters `subset` (e.g. an [`Analysis`]' `selected`)
/// from `data` with the settings' estimator; the others stay at nominal.
pub(crate) fn estimate(
    model: &Model,
    data: &Measurements,
    subset: &[usize],
    settings: &Settings,
) -> Result<Estimate> {
    match settings.estimator {
        Estimator::NewtonRaphson => newton_raphson(model, data, subset, &settings.newton),
        Estimator::IteratedEkf | Estimator::OnePassEkf => {
            let prior = match &settings.prior_sigma {
                Some(p) => p.clone(),
                None => ekf::default_prior(model),
            };
            let options = ekf::EkfOptions {
                iterated: settings.estimator == Estimator::IteratedEkf,
                noise_sigma: settings.noise_sigma.unwrap_or(model.reading_sigma()),
                ..ekf::EkfOptions::default()
            };
            ekf::ekf(model, data, subset, &prior, &options)
        }
    }
}
