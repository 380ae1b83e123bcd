//! A noise-free 7-joint arm from the Rapier bench to the identifier (issue
//! 32): the FR3 on a laser-tracker rig (no wire pulls on it, so the rigid
//! drives settle exactly), the bench in ideal mode, identified by N-R and
//! the iterated EKF.

use wirecal::bench::{Bench, Outcome, PhysicsConfig};
use wirecal::identify::{self, Estimator, Settings};
use wirecal::kinematics;
use wirecal::model::poses::{self, Pose};
use wirecal::model::{Model, Rig, Robot};
use wirecal::truth::{Perturbation, Truth};

/// The shipped tracker rig with a home and workspace for the FR3, ±8° about
/// the home: the first pose whose reflectors face the tracker (the
/// gripper's z within 15° of +x, the tracker 2.8 m along it) and where the
/// bench can zero (its links clear of one another): the model, the truth
/// and the bench in ideal mode.
fn fr3_on_the_tracker() -> (Model, Truth, Bench) {
    let robot = Robot::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/robots/fr3.toml"
    ))
    .unwrap();
    let ranges = robot.ranges();
    let physics = PhysicsConfig {
        check_moves: false,
        ideal: true,
        ..PhysicsConfig::for_robot(&robot)
    };
    let half = 8f64.to_radians();
    poses::uniform(&ranges, 4000, 5)
        .into_iter()
        .filter(|q| {
            let tool = robot.nominal_tool(q);
            tool.r[(0, 2)] > 15f64.to_radians().cos() && tool.p.x > 0.3 && tool.p.z > 0.2
        })
        .find_map(|home| {
            let mut rig = Rig::load("tracker").unwrap();
            rig.workspace = home
                .iter()
                .zip(&ranges)
                .map(|(q, (lo, hi))| ((q - half).max(*lo), (q + half).min(*hi)))
                .collect();
            rig.home = home;
            let model = Model::try_new(robot.clone(), rig).unwrap();
            let truth = Truth::draw(&model, &Perturbation::DEFAULT, 11);
            let bench = Bench::new(&model, &truth, &physics, 3).ok()?;
            Some((model, truth, bench))
        })
        .expect("a pose facing the tracker, its links clear")
}

#[test]
fn a_noise_free_seven_joint_bench_is_identified_to_its_readings_by_both_estimators() {
    let (model, truth, mut bench) = fr3_on_the_tracker();
    let (mut visited, mut measured): (Vec<Pose>, Vec<Vec<f64>>) = (Vec::new(), Vec::new());
    let mut worst_bench: f64 = 0.0;
    for q in poses::uniform(&model.rig().workspace, 300, 8) {
        let v = bench.visit(&q).unwrap();
        let Outcome::Measured(r) = &v.outcome else {
            continue;
        };
        let model_r = kinematics::readings(&model, &truth.params, &q);
        for (a, b) in r.metres.iter().zip(&model_r) {
            worst_bench = worst_bench.max((a - b).abs());
        }
        visited.push(q);
        measured.push(r.metres.clone());
        if visited.len() == 80 {
            break;
        }
    }
    println!(
        "fr3 on the tracker rig: {} poses measured, bench readings within {worst_bench:.1e} m of the model at the truth",
        visited.len()
    );
    assert_eq!(visited.len(), 80, "too few poses the tracker sights");
    // No wire pulls on the arm: the rigid drives settle onto the commanded angles.
    assert!(worst_bench <= 1e-12, "{worst_bench:e} m");
    let (calibration, control) = visited.split_at(60);
    let readings: Vec<f64> = measured[..60].concat();
    for estimator in [Estimator::NewtonRaphson, Estimator::IteratedEkf] {
        let settings = Settings {
            estimator,
            ..Settings::default()
        };
        let found = identify::identify(&model, calibration, &readings, &settings).unwrap();
        assert_eq!(found.selection.selected.len(), found.analysis.rank);
        let worst = |set: &[Pose], from: usize| {
            set.iter()
                .enumerate()
                .flat_map(|(k, q)| {
                    let a = kinematics::readings(&model, &found.estimate.params, q);
                    let b = measured[from + k].clone();
                    a.into_iter().zip(b).map(|(a, b)| (a - b).abs())
                })
                .fold(0.0, f64::max)
        };
        let (fit, unseen) = (worst(calibration, 0), worst(control, 60));
        println!(
            "{estimator:?}: {} of {} parameters, worst reading error {fit:.1e} m (calibration), {unseen:.1e} m (unseen poses)",
            found.analysis.rank,
            model.n_params()
        );
        // The bench reads the model to 1.3e-15 m; measured: N-R 2.3e-14 m,
        // the iterated EKF 2.5e-14 m (1.2e-10 m, at another home, while its
        // later passes assumed the tracker's 0.1 µm first-pass floor: the
        // prior's pull).
        assert!(fit <= 1e-12, "{estimator:?}: calibration {fit:e} m");
        assert!(unseen <= 1e-12, "{estimator:?}: unseen {unseen:e} m");
    }
}
