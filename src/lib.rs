//! wirecal: a virtual test bench and identifier for the kinematic calibration
//! of 6-DOF robot arms with draw-wire sensors (after Tiboni & Legnani).
//!
//! The flow, one direction: a [`study`] (scenario file) draws the [`truth`]
//! (the nominal [`model`] perturbed), the [`bench`] measures it (Rapier arm,
//! wire reels, feasibility), the [`log`] records the readings to MCAP and
//! reads them back into stationary windows, the identifier ([`identify`])
//! estimates the parameters from the nominal model and the readings alone,
//! and the [`report`] writes the figures; [`viz`] (Rerun) records beside.
//! [`design`] chooses rig layouts and pose grids from the model alone;
//! [`sensor`] holds the sensors' error curves and their compensation;
//! [`kinematics`] the forward kinematics, readings and Jacobians.
//!
//! Layers, lowest first. A module may import from its own layer and the
//! layers below it, never from one above (`tests/` checks every
//! `crate::` path against this line):
//!
//! layers: error seeds | model | kinematics | sensor | identify | truth | bench | log | report | viz | design | study
//!
//! The identifier sits below the truth, so it cannot see it; the log below
//! the study, so it knows models and its own messages, never scenarios or
//! reports. The command line (`src/bin/wirecal/`) sits on top of them all.

pub mod bench;
pub mod design;
pub mod error;
pub mod identify;
pub mod kinematics;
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
