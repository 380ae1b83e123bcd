//! The MCAP reader and the stationary windows of what it read.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use wirecal::log::{self, WindowOptions};

fuzz_target!(|data: &[u8]| {
    if let Ok(log) = log::read_log(data, Path::new("fuzz.mcap")) {
        let _ = log::windows(log, &WindowOptions::default());
    }
});
