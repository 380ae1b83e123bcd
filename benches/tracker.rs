//! One Newton–Raphson identification on the laser-tracker rig (three
//! reflectors) over 102 poses from nominal (noise-free readings of a
//! perturbed truth), and the same by the iterated EKF.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wirecal::identify::{self, Estimator, Settings};
use wirecal::kinematics;
use wirecal::model::Model;
use wirecal::model::poses;
use wirecal::model::rig::Rig;
use wirecal::model::robot::Robot;
use wirecal::truth::{self, Perturbation};

fn bench(c: &mut Criterion) {
    let model = Model::new(Robot::load("doghi").unwrap(), Rig::load("tracker").unwrap());
    let x_true = truth::draw(&model, &Perturbation::DEFAULT, 1);
    let set = poses::uniform(&model.rig.workspace, 102, 1);
    let readings: Vec<f64> = set
        .iter()
        .flat_map(|q| kinematics::readings(&model, &x_true, q))
        .collect();
    for (name, estimator) in [
        ("identify_tracker_nr_102poses", Estimator::NewtonRaphson),
        ("identify_tracker_ekf_102poses", Estimator::IteratedEkf),
    ] {
        let settings = Settings {
            estimator,
            ..Settings::default()
        };
        c.bench_function(name, |b| {
            b.iter(|| {
                identify::identify(
                    black_box(&model),
                    black_box(&set),
                    black_box(&readings),
                    &settings,
                )
                .unwrap()
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
