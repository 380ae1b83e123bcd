//! Record, then replay, a 102-pose run of the six-sensor isotropic rig:
//! model readings at the truth, 100 Hz samples through 1 s minimum-jerk moves
//! and 1 s dwells (about 20 400 samples, 8 channels each, with truth).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::io::Cursor;
use std::path::Path;
use wirecal::poses;
use wirecal::recorder::{Origin, Recorder, RunMetadata, asset_sources, record_model_run};
use wirecal::replay::{self, Algorithm, WindowOptions};
use wirecal::truth::{self, Perturbation};

fn record(meta: &RunMetadata) -> Vec<u8> {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), meta, true).unwrap();
    let model = rec.model().clone();
    let x = truth::draw(&model, &Perturbation::DEFAULT, 1);
    let set = poses::uniform(&model.rig.workspace, 102, 1);
    rec.truth_params(&x).unwrap();
    record_model_run(&mut rec, &x, &model.rig.home, &set, (1.0, 1.0, 100.0)).unwrap();
    rec.finish().unwrap().into_inner()
}

fn bench(c: &mut Criterion) {
    let (robot, rig) = asset_sources("doghi", "isotropic").unwrap();
    let meta = RunMetadata::new(Origin::Bench, &robot, &rig, 6, 100.0);
    let bytes = record(&meta);
    eprintln!("log: {} bytes for 102 poses", bytes.len());
    let opts = WindowOptions::default();
    let mut g = c.benchmark_group("mcap_102poses");
    g.sample_size(10);
    g.bench_function("record", |b| b.iter(|| record(black_box(&meta))));
    g.bench_function("read_and_window", |b| {
        b.iter(|| {
            let log = replay::read_log(black_box(&bytes), Path::new("bench.mcap")).unwrap();
            replay::windows(log, &opts)
        })
    });
    g.bench_function("replay_and_identify", |b| {
        b.iter(|| {
            let log = replay::read_log(black_box(&bytes), Path::new("bench.mcap")).unwrap();
            let r = replay::windows(log, &opts);
            replay::identify_replay(&r, Algorithm::Nr, "bench.mcap", &opts).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
