//! The Rerun recording of the 102-pose default run (`scenarios/default.toml`,
//! 100 Hz samples through the moves and dwells, then the identification), as
//! `wirecal run` writes it: encoded on the recorder's thread and written to a
//! file. The physics and the estimate are computed once, outside the timings.
//! Needs the `viz` feature: `cargo bench --bench rrd`.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wirecal::identify::Measurements;
use wirecal::study::pipeline;
use wirecal::study::scenario;
use wirecal::viz::{self, RecordingOptions};

fn bench(c: &mut Criterion) {
    let loaded = scenario::load(None, &[], None).unwrap();
    let s = &loaded.scenario;
    let model = pipeline::model(&loaded, &s.rig).unwrap();
    let mut samples = Vec::new();
    let sim = pipeline::simulate(s, model, s.seed, &mut |x| samples.push(x.clone())).unwrap();
    let (poses, readings) = sim.measurements();
    let data = Measurements {
        poses: &poses,
        readings: &readings,
    };
    let estimate = viz::identify_all(&sim.model, &data).unwrap();
    let dir = std::env::temp_dir().join(format!("wirecal-bench-rrd-{}", std::process::id()));
    let path = dir.join("bench.rrd");
    let options = RecordingOptions::default();
    let record = || {
        viz::record_simulation(
            &path,
            &sim,
            black_box(&samples),
            estimate.as_ref(),
            &options,
        )
        .unwrap()
    };
    record();
    eprintln!(
        "default run: {} visits, {} samples; recording {} bytes",
        sim.visits.len(),
        samples.len(),
        std::fs::metadata(&path).map_or(0, |m| m.len())
    );
    let mut g = c.benchmark_group("rrd_default_102poses");
    g.sample_size(10);
    g.bench_function("record", |b| b.iter(record));
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
