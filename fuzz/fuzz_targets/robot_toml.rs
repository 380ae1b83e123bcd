//! The robot asset parser (TOML).
#![no_main]

use libfuzzer_sys::fuzz_target;
use wirecal::model::Source;
use wirecal::model::Robot;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let src = Source {
        path: "fuzz/robot.toml".into(),
        text: text.to_string(),
    };
    let _ = Robot::parse(&src);
});
