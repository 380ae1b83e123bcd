//! The Kalman identifiers against the model and against Newton–Raphson.

use crate::fixtures::{model, noisy, simulate, subset};
use wirecal::identify::ekf::{self, EkfOptions};
use wirecal::identify::evaluate;
use wirecal::identify::{self, Measurements, NewtonOptions};
use wirecal::model::poses::{self};
use wirecal::truth::{self, Perturbation};

#[test]
fn iterated_ekf_reaches_the_exact_fit_on_noise_free_readings() {
    for (rig, n) in [
        ("isotropic-shared", None),
        ("portal", Some(6)),
        ("portal", Some(1)),
    ] {
        let model = model(rig, n);
        let x_true = truth::draw(&model, &Perturbation::DEFAULT, 21);
        let cal = poses::uniform(&model.rig.workspace, 100, 5);
        let ctl = poses::uniform(&model.rig.workspace, 40, 6);
        let r = simulate(&model, &x_true, &cal);
        let sel = subset(&model, &cal);
        let prior = Perturbation::DEFAULT.sigmas(&model);
        let data = Measurements {
            poses: &cal,
            readings: &r,
        };
        let opts = EkfOptions {
            noise_sigma: 0.0,
            ..EkfOptions::default()
        };
        let it = ekf::ekf(&model, &data, &sel, &prior, &opts).unwrap();
        let plain = ekf::ekf(
            &model,
            &data,
            &sel,
            &prior,
            &EkfOptions {
                iterated: false,
                ..opts
            },
        )
        .unwrap();
        let e_it = evaluate::transducer_errors(&model, &it.params, &data);
        let e_plain = evaluate::transducer_errors(&model, &plain.params, &data);
        let r_ctl = simulate(&model, &x_true, &ctl);
        let e_ctl = evaluate::transducer_errors(
            &model,
            &it.params,
            &Measurements {
                poses: &ctl,
                readings: &r_ctl,
            },
        );
        println!(
            "{rig} {n:?}: plain EKF E_T {:.2e} m, iterated {:.2e} m (control {:.2e}) after {} passes",
            e_plain.rms,
            e_it.rms,
            e_ctl.rms,
            it.summary.iterations.len()
        );
        assert!(
            it.summary.termination.converged(),
            "{}",
            it.summary.report()
        );
        assert!(
            e_it.rms <= 1e-9 && e_ctl.rms <= 1e-9,
            "{rig}: {e_it:?} {e_ctl:?}\n{}",
            it.summary.report()
        );
        // The plain filter improves on nominal but keeps its linearisation error.
        let before = evaluate::transducer_errors(&model, &model.nominal_params(), &data);
        // Measured after/before: 0.0012 (isotropic), 0.0164 and 0.0022 (portals).
        assert!(
            e_plain.rms < 0.05 * before.rms && e_plain.rms > e_it.rms,
            "{e_plain:?}"
        );
    }
}

/// With 0.1 mm noise and a weak prior, the MAP estimate of the iterated EKF
/// and the least-squares estimate of Newton–Raphson agree well inside their σ,
/// and so do their covariances.
#[test]
fn iterated_ekf_agrees_with_newton_raphson_on_noisy_readings() {
    // Shared points: every subset direction well determined, so a prior 10×
    // the perturbation holds none of them (the eyelets' 3 mm levers leave the
    // gripper frame's rotation weak enough for the prior to matter).
    let model = model("isotropic-shared", None);
    let x_true = truth::draw(&model, &Perturbation::DEFAULT, 22);
    let cal = poses::uniform(&model.rig.workspace, 102, 7);
    let r = noisy(&simulate(&model, &x_true, &cal), 1e-4, 9);
    let sel = subset(&model, &cal);
    let data = Measurements {
        poses: &cal,
        readings: &r,
    };
    let nr = identify::newton_raphson(&model, &data, &sel, &NewtonOptions::default()).unwrap();
    let prior = Perturbation::DEFAULT.sigmas(&model) * 10.0;
    let k = ekf::ekf(
        &model,
        &data,
        &sel,
        &prior,
        &EkfOptions {
            noise_sigma: 1e-4,
            ..EkfOptions::default()
        },
    )
    .unwrap();
    let worst = sel
        .iter()
        .enumerate()
        .map(|(a, &i)| ((k.params[i] - nr.params[i]) / nr.std_dev[a]).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.1, "EKF and N–R differ by {worst} σ");
    let ratio: Vec<f64> = (0..sel.len())
        .map(|a| k.std_dev[a] / nr.std_dev[a])
        .collect();
    // The filter's σ comes from the stated noise (1e-4 m), N-R's from its
    // estimate σ̂: their ratio is σ/σ̂, less what the prior adds, which can
    // only shrink a variance (a prior 10x the perturbation: a few %).
    let c = 1e-4 / nr.noise_sigma;
    let (lo, hi) = ratio.iter().fold((f64::MAX, 0.0f64), |(a, b), &r| {
        (a.min(r / c), b.max(r / c))
    });
    println!("EKF/N-R σ ratios over σ/σ̂ = {c:.4}: {lo:.4}..{hi:.4}");
    assert!(
        lo > 0.95 && hi < 1.0 + 1e-3,
        "σ ratios over σ/σ̂ {lo}..{hi}: {ratio:?}"
    );
    let e_k = evaluate::transducer_errors(&model, &k.params, &data).rms;
    let e_nr = evaluate::transducer_errors(&model, &nr.params, &data).rms;
    assert!((e_k / e_nr - 1.0).abs() < 1e-3, "E_T {e_k} vs {e_nr}");
}

#[test]
fn bad_priors_are_rejected() {
    let model = model("portal", Some(2));
    let cal = poses::uniform(&model.rig.workspace, 10, 1);
    let r = simulate(&model, &model.nominal_params(), &cal);
    let mut prior = Perturbation::DEFAULT.sigmas(&model);
    prior[3] = 0.0;
    let err = ekf::ekf(
        &model,
        &Measurements {
            poses: &cal,
            readings: &r,
        },
        &[2, 3],
        &prior,
        &EkfOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("beta1") && err.contains("positive"), "{err}");
}
