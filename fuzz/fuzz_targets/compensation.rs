//! The compensation table: parsing, and applying it to readings of the
//! isotropic rig, as `wirecal replay --compensation` does.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use wirecal::sensor::compensation::{self, Compensation};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(table) = Compensation::parse(Path::new("fuzz.toml"), text) {
        let model = common::model();
        // Two poses of readings across the sensors' range.
        let mut readings: Vec<f64> = (0..2 * model.n_sensors())
            .map(|i| (i as f64 - 6.0) * 0.05)
            .collect();
        let _ = compensation::apply(model, &table, &mut readings);
    }
});
