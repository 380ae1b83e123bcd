//! The rig asset parser.
#![no_main]

use libfuzzer_sys::fuzz_target;
use wirecal::model::Source;
use wirecal::model::Rig;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let src = Source {
        path: "fuzz/rig.toml".into(),
        text: text.to_string(),
    };
    let _ = Rig::parse(&src);
});
