//! The default scenario end to end (simulate 102 poses, record the MCAP log,
//! read it back, N-R and EKF on three splits, report and plots), and one
//! Figure-10 trial.

use criterion::{Criterion, criterion_group, criterion_main};
use wirecal::study::{pipeline, scenario};

fn bench(c: &mut Criterion) {
    let loaded = scenario::load(None, &[], None).unwrap();
    let mut g = c.benchmark_group("scenario");
    g.sample_size(10);
    g.bench_function("default_end_to_end", |b| {
        b.iter(|| {
            let run = pipeline::run_single(&loaded, std::path::Path::new("log.mcap"), &mut |_| {})
                .unwrap();
            let r = &run.report;
            (r.json().unwrap(), r.markdown(), r.plots(), run.log.len())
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
