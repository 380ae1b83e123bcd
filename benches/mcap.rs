//! Record, then replay, the 102-pose default run (`scenarios/default.toml`:
//! the physics bench, six sensors on the isotropic rig, 100 Hz samples through
//! the moves and dwells). The physics is simulated once, outside the timings.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::io::Cursor;
use std::path::Path;
use wirecal::identify::Estimator;
use wirecal::log::{self, WindowOptions};
use wirecal::study::pipeline;
use wirecal::study::pipeline::record_simulation;
use wirecal::study::scenario;

fn bench(c: &mut Criterion) {
    let loaded = scenario::load(None, &[], None).unwrap();
    let s = &loaded.scenario;
    let model = pipeline::model(&loaded, &s.rig).unwrap();
    let mut samples = Vec::new();
    let sim = pipeline::simulate(s, model, s.seed, &mut |x| samples.push(x.clone())).unwrap();
    let record = || {
        record_simulation(Cursor::new(Vec::new()), &loaded, &sim, black_box(&samples))
            .unwrap()
            .into_inner()
    };
    let bytes = record();
    let opts = WindowOptions::default();
    let r = log::windows(
        log::read_log(&bytes, Path::new("bench.mcap")).unwrap(),
        &opts,
    );
    eprintln!(
        "default run: {} visits, {} measured, {} samples; log {} bytes; replay finds {} windows",
        sim.visits.len(),
        sim.measurements().0.len(),
        samples.len(),
        bytes.len(),
        r.windows.len()
    );
    let scenario = wirecal::study::replay::scenario_of(&r.log, Path::new("bench.mcap")).unwrap();
    let mut g = c.benchmark_group("mcap_default_102poses");
    g.sample_size(10);
    // Reported per byte of log (criterion's MiB/s).
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("record", |b| b.iter(record));
    g.bench_function("read_and_window", |b| {
        b.iter(|| {
            let log = log::read_log(black_box(&bytes), Path::new("bench.mcap")).unwrap();
            log::windows(log, &opts)
        })
    });
    g.bench_function("replay_and_identify_nr", |b| {
        b.iter(|| {
            let log = log::read_log(black_box(&bytes), Path::new("bench.mcap")).unwrap();
            let r = log::windows(log, &opts);
            wirecal::study::replay::calibrate_replay(&r, &scenario, &[Estimator::NewtonRaphson])
                .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
