//! What more than one target needs (a folder, not a file, so it is no target).

use std::sync::OnceLock;
use wirecal::model::{Model, Rig, Robot};

/// The DOGHI stand-in on the isotropic rig, built once per process.
pub fn model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| {
        Model::new(
            Robot::load("doghi").expect("built-in robot"),
            Rig::load("isotropic").expect("built-in rig"),
        )
    })
}
