//! The default scenario end to end (simulate 102 poses, N-R and EKF on three
//! splits, report), and one Figure-10 trial.

use criterion::{Criterion, criterion_group, criterion_main};
use wirecal::{pipeline, scenario};

fn bench(c: &mut Criterion) {
    let loaded = scenario::load(None, &[], None).unwrap();
    let mut g = c.benchmark_group("scenario");
    g.sample_size(10);
    g.bench_function("default_end_to_end", |b| {
        b.iter(|| {
            let s = &loaded.scenario;
            let model = pipeline::model(&loaded, &s.rig).unwrap();
            let sim = pipeline::simulate(s, model, s.seed, &mut |_| {}).unwrap();
            let report = pipeline::calibrate_simulation(s, &sim).unwrap();
            (report.json().unwrap(), report.markdown(), report.plots())
        })
    });
    let f10 = scenario::load(
        Some(std::path::Path::new("scenarios/figure10.toml")),
        &[],
        None,
    )
    .unwrap();
    g.bench_function("figure10_one_trial_isotropic", |b| {
        b.iter(|| pipeline::trial(&f10, 6, 0, 10).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
