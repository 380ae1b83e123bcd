//! wirecal: a virtual test bench and identifier for the kinematic calibration
//! of 6-DOF robot arms with draw-wire sensors (after Tiboni & Legnani).
//!
//! The flow, one direction: a [`study`] (scenario file) draws the [`truth`]
//! (the nominal [`model`] perturbed), the [`bench`](mod@bench) measures it (Rapier arm,
//! wire reels, feasibility), the [`log`] records the readings to MCAP and
//! reads them back into stationary windows, the identifier ([`identify`])
//! estimates the parameters from the nominal model and the readings alone,
//! and the [`report`] writes the figures; [`viz`] (Rerun) records beside.
//! [`design`] chooses rig layouts and pose grids from the model alone;
//! [`sensor`] holds the sensors' error curves and their compensation;
//! [`kinematics`] the forward kinematics, readings and Jacobians.
//!
//! ## Identifying from your own readings
//!
//! The front door, [`identify::identify`], needs no simulator and no truth:
//! the nominal model (built-in assets or your own files), the commanded poses
//! (joint angles, rad) and one reading per sensor at each (m, pose-major).
//! It analyses identifiability on those poses, estimates the identifiable
//! subset (Newton–Raphson unless [`identify::Settings`] say otherwise) and
//! holds the rest at nominal, as a run does:
//!
//! ```
//! use wirecal::model::poses;
//! use wirecal::{Model, Rig, Robot, Settings, identify};
//!
//! let model = Model::new(Robot::load("doghi")?, Rig::load("isotropic")?);
//! // Your rig's poses and readings go here: these are the nominal model's
//! // with the second joint axis 0.5 mm off (`a2`).
//! let poses = poses::uniform(&model.rig.workspace, 30, 1);
//! let a2 = model.index_of("a2").unwrap();
//! let mut x = model.nominal_params();
//! x[a2] += 0.5e-3;
//! let readings: Vec<f64> = poses
//!     .iter()
//!     .flat_map(|q| wirecal::readings(&model, &x, q))
//!     .collect();
//!
//! let id = identify::identify(&model, &poses, &readings, &Settings::default())?;
//! let summary = &id.estimate.summary;
//! assert!(summary.termination.converged(), "{}", summary.report());
//! assert!((id.estimate.params[a2] - 0.5e-3).abs() < 1e-9);
//! for p in &id.parameters {
//!     // σ for what was estimated; a held parameter says why (`p.choice.status`).
//!     let sigma = p.sigma.map_or("held".into(), |s| format!("σ {s:.1e}"));
//!     println!("{:<6} {:+.6} m or rad, {sigma}", p.name, p.estimate - p.nominal);
//! }
//! # Ok::<(), wirecal::Error>(())
//! ```
//!
//! `examples/identify_readings.rs` does the same from a CSV file. Errors read
//! as sentences and carry an [`ErrorKind`] (a missing file, bad input at a
//! place in a file, data that cannot identify the model, a damaged log, …).
//!
//! ## The front
//!
//! The crate root re-exports the front door on short paths: [`Model`],
//! [`Robot`], [`Rig`] and its [`Layout`], the joint [`Pose`], [`readings`]
//! (a model's sensor readings at a pose), the identifier's [`Settings`],
//! [`Estimator`], [`Identification`] and [`Summary`], the log's
//! [`Recorder`], [`Replay`] and [`replay_file`], the scenario runner [`run`]
//! with [`load_scenario`] and its [`Loaded`] scenario, and the errors. The
//! rest is in its stage, on one path: a stage's submodules are private and
//! it re-exports flat what a user names (`model::SensorHardware`,
//! `identify::NewtonOptions`), except a submodule that is a namespace of
//! functions read with its name (`model::poses::uniform`,
//! `kinematics::ik::solve`, `study::scenario::load_text`), whose items stay
//! under it.
//!
//! Layers, lowest first. A module may import from its own layer and the
//! layers below it, never from one above (`tests/` checks every
//! `crate::` path against this line):
//!
//! layers: error seeds csv_file linalg | model | kinematics | sensor | identify | truth | bench | log | report | viz | design | study
//!
//! The identifier sits below the truth, so it cannot see it; the log below
//! the study, so it knows models and its own messages, never scenarios or
//! reports. The command line (`src/bin/wirecal/`) sits on top of them all.

#![warn(missing_docs, unreachable_pub)]

pub mod bench;
pub(crate) mod csv_file;
pub mod design;
mod error;
pub mod identify;
pub mod kinematics;
pub(crate) mod linalg;
pub mod log;
pub mod model;
pub mod report;
pub mod seeds;
pub mod sensor;
pub mod study;
pub mod truth;
#[cfg(feature = "viz")]
pub mod viz;

pub use error::{Error, ErrorKind, Result};

// The front door, on one short path each: the model, the poses and readings,
// the identifier, the log, the scenario runner (the rest stays in its stage).
pub use identify::{Estimator, Identification, Settings, Summary};
pub use kinematics::readings;
pub use log::{Recorder, Replay, replay_file};
pub use model::poses::Pose;
pub use model::{Layout, Model, Rig, Robot};
pub use study::run_folder::run;
pub use study::scenario::{Loaded, load as load_scenario};
