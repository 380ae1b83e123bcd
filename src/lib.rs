//! wirecal: a virtual test bench and identifier for the kinematic calibration
//! of 6-DOF robot arms with draw-wire sensors (after Tiboni & Legnani).
//!
//! Flow ([`pipeline`]): [`scenario`] → [`truth`] → [`bench`] → [`recorder`]
//! (MCAP) → [`replay`] → identifier → [`report`], with `viz` (Rerun) beside.
//! The identifier ([`identifiability`], [`identify`], [`ekf`], orchestrated by
//! [`calibrate`]) knows only nominal models ([`model::Model`]) and readings;
//! truth reaches only [`evaluate`] and [`iso9283`], which measures the true
//! robot's repeatability on the bench (ISO 9283: the floor a calibration is
//! held against), with poses from the nominal model's [`ik`].

pub mod assets;
pub mod bench;
pub mod calibrate;
pub mod characterise;
pub mod compensation;
pub mod design;
pub mod ekf;
pub mod error;
pub mod evaluate;
pub mod expect;
pub mod frame;
pub mod identifiability;
pub mod identify;
pub mod ik;
pub mod import;
pub mod iso9283;
pub mod kinematics;
pub mod layout;
pub mod model;
pub mod pipeline;
pub mod plan;
pub mod plot;
pub mod polyfit;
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
