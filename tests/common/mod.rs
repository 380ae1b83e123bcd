//! Helpers shared by the model-level tests: the shipped models, model-made
//! readings, and the default identifiable subset.
#![allow(dead_code)] // Each test binary uses its own share of these.

use nalgebra::DVector;
use wirecal::identify::{self, Settings};
use wirecal::kinematics;
use wirecal::model::Model;
use wirecal::model::poses::Pose;
use wirecal::model::rig::Rig;
use wirecal::model::robot::Robot;

/// The DOGHI stand-in on a shipped rig, optionally cut to its first `sensors`.
pub fn model(rig: &str, sensors: Option<usize>) -> Model {
    let mut r = Rig::load(rig).unwrap();
    if let Some(n) = sensors {
        r = r.with_sensors(n).unwrap();
    }
    Model::new(Robot::load("doghi").unwrap(), r)
}

/// The model's readings at parameters `x`, pose-major.
pub fn simulate(model: &Model, x: &DVector<f64>, poses: &[Pose]) -> Vec<f64> {
    poses
        .iter()
        .flat_map(|q| kinematics::readings(model, x, q))
        .collect()
}

/// The identifiable subset the front door estimates by default.
pub fn subset(model: &Model, poses: &[Pose]) -> Vec<usize> {
    identify::identifiable(model, poses, &Settings::default())
        .unwrap()
        .selected
}
