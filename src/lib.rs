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
//! use wirecal::identify::{self, Settings};
//! use wirecal::model::{Model, poses, rig::Rig, robot::Robot};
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
//!     .flat_map(|q| wirecal::kinematics::readings(&model, &x, q))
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
//! Layers, lowest first. A module may import from its own layer and the
//! layers below it, never from one above (`tests/` checks every
//! `crate::` path against this line):
//!
//! layers: error seeds csv_file linalg | model | kinematics | sensor | identify | truth | bench | log | report | viz | design | study
//!
//! The identifier sits below the truth, so it cannot see it; the log below
//! the study, so it knows models and its own messages, never scenarios or
//! reports. The command line (`src/bin/wirecal/`) sits on top of them all.

pub mod bench;
pub(crate) mod csv_file;
pub mod design;
pub mod error;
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
