//! The characterisation bench: one sensor's full protocol on the slide
//! (650 mm in 50 mm steps, four passes, the fit and the degree search), and
//! the degree search alone on its 56 readings.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wirecal::bench::characterise::{self, Protocol};
use wirecal::model::Model;
use wirecal::model::Rig;
use wirecal::model::Robot;
use wirecal::sensor::polyfit;
use wirecal::truth::{Perturbation, Truth};

fn bench(c: &mut Criterion) {
    let model = Model::new(
        Robot::load("doghi").unwrap(),
        Rig::load("isotropic").unwrap(),
    );
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    let protocol = Protocol::default();
    let mut group = c.benchmark_group("characterise");
    group.sample_size(10);
    group.bench_function("one_sensor_protocol", |b| {
        b.iter(|| black_box(characterise::sensor(&model, &truth, 0, &protocol, 1).unwrap()))
    });
    let r = characterise::sensor(&model, &truth, 0, &protocol, 1).unwrap();
    let p: Vec<f64> = r.points.iter().map(|x| x.payout_m).collect();
    let e: Vec<f64> = r.points.iter().map(|x| x.error_m).collect();
    group.bench_function("degree_search_56_readings", |b| {
        b.iter(|| black_box(polyfit::select(&p, &e, 5, 0.01).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
