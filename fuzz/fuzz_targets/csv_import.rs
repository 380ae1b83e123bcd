//! The CSV import: parsing, and the range checks against the DOGHI stand-in
//! on the isotropic rig, as `wirecal import` does.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use std::sync::OnceLock;
use wirecal::log::import;
use wirecal::model::{Model, rig::Rig, robot::Robot};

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
    let file = Path::new("fuzz.csv");
    let model = model();
    if let Ok(rows) = import::parse_csv(file, text, model.n_sensors()) {
        let _ = import::check_ranges(file, &rows, model, model.rig.hardware.resolution());
    }
});
