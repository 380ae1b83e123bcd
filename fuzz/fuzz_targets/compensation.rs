//! The compensation table: parsing, and applying it to readings of the
//! isotropic rig, as `wirecal replay --compensation` does.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use std::sync::OnceLock;
use wirecal::model::{Model, rig::Rig, robot::Robot};
use wirecal::sensor::compensation::{self, Compensation};

fn model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| {
        Model::new(
            Robot::load("doghi").expect("built-in robot"),
            Rig::load("isotropic").expect("built-in rig"),
        )
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(table) = Compensation::parse(Path::new("fuzz.toml"), text) {
        let model = model();
        // Two poses of readings across the sensors' range.
        let mut readings: Vec<f64> = (0..2 * model.n_sensors())
            .map(|i| (i as f64 - 6.0) * 0.05)
            .collect();
        let _ = compensation::apply(model, &table, &mut readings);
    }
});
