//! The identifier: identifiability, Newton–Raphson, the EKF, the evaluation
//! indices and the calibration job. It knows nominal models and readings only.

pub mod calibrate;
pub mod ekf;
pub mod evaluate;
pub mod identifiability;
pub mod newton_raphson;

pub use newton_raphson::*;
