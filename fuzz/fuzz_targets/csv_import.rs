//! The CSV import: parsing, and the range checks against the DOGHI stand-in
//! on the isotropic rig, as `wirecal import` does.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use wirecal::log::import;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let file = Path::new("fuzz.csv");
    let model = common::model();
    if let Ok(rows) = import::parse_csv(file, text, model.robot(), model.n_sensors()) {
        let _ = import::check_ranges(file, &rows, model, model.rig().hardware.resolution());
    }
});
