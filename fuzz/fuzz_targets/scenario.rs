//! The scenario loader with `--set` overrides: the input's leading lines
//! `--set KEY=VALUE` are overrides, the rest is the scenario file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use wirecal::study::scenario;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut overrides = Vec::new();
    let mut rest = text;
    while let Some(line) = rest.strip_prefix("--set ") {
        let (o, tail) = line.split_once('\n').unwrap_or((line, ""));
        overrides.push(o.to_string());
        rest = tail;
    }
    // The loader reads a file (relative paths in it resolve beside it): one per process.
    let path = PathBuf::from(format!(
        "/tmp/wirecal-fuzz-scenario-{}.toml",
        std::process::id()
    ));
    if std::fs::write(&path, rest).is_err() {
        return;
    }
    let _ = scenario::load(Some(&path), &overrides, None);
});
