//! A shard file (`wirecal run --shard K/N`'s output) through what `wirecal
//! merge` does with it: parse and check it, merge it with its sweep's other
//! shards (none: a one-shard sweep merges, any other is refused), aggregate
//! the trials, and check the scenario's expectations against the aggregate.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::{Path, PathBuf};
use wirecal::study::{expect, shards, sweep};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // Not named shard-K-of-N.json: the name would have to agree with the text.
    let path = Path::new("fuzz/parts/fuzz.json");
    let Ok(shard) = shards::parse_file(path, text) else {
        return;
    };
    let file = shards::ShardFile {
        path: PathBuf::from(path),
        shard,
    };
    let Ok(merged) = shards::merge(vec![file], None) else {
        return;
    };
    let report = sweep::aggregate(&merged.loaded.scenario, merged.trials)
        .expect("merged trials aggregate: each once, of the scenario's configurations");
    let _ = report.answer();
    let _ = expect::check_sweep(&merged.loaded.scenario.expect, &report);
});
