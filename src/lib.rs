//! wirecal: a virtual test bench and identifier for the kinematic calibration
//! of 6-DOF robot arms with draw-wire sensors (after Tiboni & Legnani).
//!
//! Flow ([`pipeline`]): [`scenario`] → [`truth`] → [`bench`] → [`recorder`]
//! (MCAP) → [`replay`] → identifier → [`report`], with `viz` (Rerun) beside.
//! The identifier ([`identifiability`], [`identify`], [`ekf`], orchestrated by
//! [`calibrate`]) knows only nominal models ([`model::Model`]) and readings;
//! truth reaches only [`evaluate`].

pub mod assets;
pub mod bench;
pub mod calibrate;
pub mod ekf;
pub mod error;
pub mod evaluate;
pub mod expect;
pub mod frame;
pub mod identifiability;
pub mod identify;
pub mod import;
pub mod kinematics;
pub mod model;
pub mod pipeline;
pub mod plan;
pub mod plot;
pub mod poses;
pub mod recorder;
pub mod replay;
pub mod report;
pub mod rig;
pub mod robot;
pub mod scenario;
pub mod sweep;
pub mod truth;
#[cfg(feature = "viz")]
pub mod viz;

pub use error::{Error, Result};
