//! The robot asset parser (URDF).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use wirecal::model::urdf::{self, UrdfOptions};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = urdf::parse(Path::new("fuzz/robot.urdf"), text, &UrdfOptions::default());
});
