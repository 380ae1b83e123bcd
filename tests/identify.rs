//! Closed-loop identification on model-generated readings.

use nalgebra::DVector;
use wirecal::evaluate::{self, Alignment};
use wirecal::identifiability::{self, Priority};
use wirecal::identify::{self, Data, Options};
use wirecal::kinematics;
use wirecal::model::Model;
use wirecal::poses::{self, Pose};
use wirecal::rig::Rig;
use wirecal::robot::Robot;
use wirecal::truth::{self, Perturbation};

fn model(rig: &str, sensors: Option<usize>) -> Model {
    let mut r = Rig::load(rig).unwrap();
    if let Some(n) = sensors {
        r = r.with_sensors(n).unwrap();
    }
    Model::new(Robot::load("doghi").unwrap(), r)
}

fn simulate(model: &Model, x: &DVector<f64>, poses: &[Pose]) -> Vec<f64> {
    poses
        .iter()
        .flat_map(|q| kinematics::readings(model, x, q))
        .collect()
}

fn subset(model: &Model, poses: &[Pose]) -> Vec<usize> {
    let p = Priority::parse(model, identifiability::DEFAULT_PRIORITY).unwrap();
    identifiability::analyse(
        model,
        &model.nominal_params(),
        poses,
        &p,
        identifiability::RTOL,
    )
    .unwrap()
    .selected
}

#[test]
fn noise_free_closed_loop_recovers_the_truth_for_every_rig() {
    let cases: Vec<(&str, Option<usize>)> = (1..=6)
        .map(|n| ("portal", Some(n)))
        .chain([("isotropic", None)])
        .collect();
    for (rig, n) in cases {
        let model = model(rig, n);
        let x_true = truth::draw(&model, &Perturbation::DEFAULT, 42);
        let cal = poses::uniform(&model.rig.workspace, 100, 1);
        let ctl = poses::uniform(&model.rig.workspace, 50, 2);
        let r_cal = simulate(&model, &x_true, &cal);
        let r_ctl = simulate(&model, &x_true, &ctl);
        let sel = subset(&model, &cal);
        let data = Data {
            poses: &cal,
            readings: &r_cal,
        };
        let est = identify::newton_raphson(&model, &data, &sel, &Options::default()).unwrap();
        let label = format!("{rig} {n:?}");
        assert!(
            est.summary.termination.converged(),
            "{label}: {}",
            est.summary.report()
        );
        let before = evaluate::transducer_errors(&model, &model.nominal_params(), &data);
        let e_cal = evaluate::transducer_errors(&model, &est.params, &data);
        let e_ctl = evaluate::transducer_errors(
            &model,
            &est.params,
            &Data {
                poses: &ctl,
                readings: &r_ctl,
            },
        );
        assert!(
            before.rms > 1e-4,
            "{label}: the perturbation must be visible, E_T = {}",
            before.rms
        );
        assert!(
            e_cal.rms <= 1e-9 && e_cal.max <= 1e-9,
            "{label}: calibration E_T {e_cal:?}\n{}",
            est.summary.report()
        );
        assert!(
            e_ctl.rms <= 1e-9 && e_ctl.max <= 1e-9,
            "{label}: control E_T {e_ctl:?}"
        );

        let a = evaluate::align(&model, &est.params, &x_true, &cal);
        let pe = evaluate::pose_errors(&model, &est.params, &x_true, &ctl, &a);
        assert!(pe.position_max <= 1e-9, "{label}: aligned position {pe:?}");
        assert!(pe.rotation_max <= 1e-9, "{label}: aligned rotation {pe:?}");
        // Without alignment the gauge shows: the raw errors are of the perturbation's order.
        let raw = evaluate::pose_errors(&model, &est.params, &x_true, &ctl, &Alignment::none());
        assert!(raw.position_rms > 1e-5, "{label}: raw {raw:?}");
        println!(
            "{label}: E_T {:.2e} -> {:.2e} (control {:.2e}), aligned pose {:.1e} m {:.1e} rad, {} iterations",
            before.rms,
            e_cal.rms,
            e_ctl.rms,
            pe.position_max,
            pe.rotation_max,
            est.summary.iterations.len()
        );
    }
}
