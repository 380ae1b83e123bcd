//! The prediction's systematic terms (design::systematic) against
//! independent computations: the bench's own settled link offsets, a
//! nonlinear identification from readings taken at the offset joints, and
//! Monte Carlo on the bench.

use crate::fixtures;
use wirecal::bench::{Bench, PhysicsConfig};
use wirecal::design::predict::{self, Bias, NoiseBudget};
use wirecal::design::systematic::{self, Systematics};
use wirecal::identify::evaluate::{self, WorldFrame};
use wirecal::identify::{self, Settings};
use wirecal::kinematics;
use wirecal::model::JOINTS;
use wirecal::model::poses::{self, Pose};
use wirecal::study::prediction::{self, PredictOptions};
use wirecal::study::{pipeline, scenario};
use wirecal::truth::{self, Perturbation, Truth};

/// No joint repeatability: what is left of a link's offset is systematic.
fn quiet() -> PhysicsConfig {
    PhysicsConfig {
        joint_repeatability: vec![0.0; JOINTS],
        ..PhysicsConfig::default()
    }
}

/// The lost motion (play over the visit order) and the compliance (τ/K at
/// the nominal geometry) are where the bench's links settle, joint by joint.
#[test]
fn systematic_joint_offsets_are_where_the_bench_settles() {
    let model = fixtures::model("isotropic", None);
    let x = model.nominal_params();
    let n = model.n_sensors();
    let nominal = Truth {
        params: x.clone(),
        zero_error: vec![0.0; n],
        nonlinearity_sign: vec![1.0; n],
        encoder_phase: vec![0.0; n],
        gain: vec![0.0; n],
    };
    let physics = quiet();
    let visits = poses::uniform(&model.rig().workspace, 8, 21);
    let predicted = systematic::visit_bias(&model, &physics, &visits, Systematics::ALL).unwrap();
    let mut bench = Bench::new(&model, &nominal, &physics, 3).unwrap();
    let (mut worst, mut largest): (f64, f64) = (0.0, 0.0);
    for (q, d) in visits.iter().zip(&predicted.joints) {
        let v = bench.visit(q).unwrap();
        for j in 0..JOINTS {
            let settled = v.truth.q[j] - q[j];
            worst = worst.max((settled - d[j]).abs());
            largest = largest.max(settled.abs());
        }
    }
    println!("link offsets: largest {largest:.3e} rad, predicted to within {worst:.2e} rad");
    // The lost motion alone is ±1.85 mrad on the first three joints.
    assert!(largest > 1.5e-3, "largest offset {largest:e} rad");
    // τ is taken at the command, not at the settled pose: a second-order difference.
    assert!(worst < 2e-5, "worst {worst:e} rad of {largest:e}");
}

/// The bias's share of E_Spos and E_T is what a nonlinear Newton–Raphson
/// identification gives from noise-free readings taken at the offset joints.
#[test]
fn bias_shift_matches_a_nonlinear_identification() {
    for (rig, sensors) in [("isotropic", None), ("portal", Some(4))] {
        let model = fixtures::model(rig, sensors);
        let physics = quiet();
        let all = poses::uniform(&model.rig().workspace, 60, 9);
        let which = Systematics {
            lip: false,
            ..Systematics::ALL
        };
        let bias = systematic::visit_bias(&model, &physics, &all, which).unwrap();
        let x_true = truth::draw(&model, &Perturbation::DEFAULT, 4);
        // Readings at the links' true angles, zeroed at home as the bench zeroes them.
        let home = model.rig().home;
        let home_d = bias.home;
        let at = |q: &Pose, d: &Pose| -> Vec<f64> {
            let qa = Pose::from_fn(JOINTS, |j| q[j] + d[j]);
            kinematics::readings(&model, &x_true, &qa)
        };
        let zero: Vec<f64> = at(&home, &home_d)
            .iter()
            .zip(kinematics::readings(&model, &x_true, &home))
            .map(|(a, b)| a - b)
            .collect();
        let readings: Vec<f64> = all
            .iter()
            .zip(&bias.joints)
            .flat_map(|(q, d)| at(q, d).into_iter().zip(zero.clone()).map(|(r, z)| r - z))
            .collect();
        // Nothing held as weak (a stated σ of 0): the bias alone, on one truth.
        let settings = Settings {
            noise_sigma: Some(0.0),
            ..Settings::default()
        };
        let id = identify::identify(&model, &all, &readings, &settings).unwrap();
        let est = &id.estimate.params;
        let a = evaluate::align(&model, est, &x_true, &all, WorldFrame::BestFit);
        let e = evaluate::pose_errors(&model, est, &x_true, &all, &a);
        let silent = NoiseBudget {
            reading_sigma: 0.0,
            resolution: 0.0,
            compensation_residual: 0.0,
            joint_sigma: vec![0.0; JOINTS],
            lost_motion: vec![0.0; JOINTS],
        };
        let b = Bias {
            calibration: bias.readings.clone(),
            control: Vec::new(),
            lost_motion: true,
        };
        let p = predict::predict_biased(&model, &all, &[], &silent, &settings, &b).unwrap();
        let et = evaluate::transducer_errors(
            &model,
            est,
            &identify::Measurements {
                poses: &all,
                readings: &readings,
            },
        )
        .rms;
        for (name, got, want) in [
            ("E_Spos", p.calibration().e_spos, e.position_rms),
            ("E_Srot", p.calibration().e_srot, e.rotation_rms),
            ("E_T", p.calibration().e_t, et),
        ] {
            println!("{rig} {sensors:?} {name}: predicted {got:.4e}, identified {want:.4e}");
            assert!(
                (got / want - 1.0).abs() < 0.05,
                "{rig} {sensors:?} {name}: predicted {got:.4e}, identified {want:.4e}"
            );
        }
    }
}

/// The case the bench check runs: two layouts far apart in accuracy, 40
/// poses, the sensors' curves and stretch switched off (compensating them
/// would characterise every trial's sensors on the slide first), faster
/// moves and a 2 ms step (the springs settle to τ/K whatever the step).
const SMALL_CASE: &str = r#"
name = "predict-vs-bench"
seed = 3
[poses]
count = 40
[physics]
dt = 0.002
max_joint_speed = 3.0
max_joint_accel = 12.0
[identification]
algorithms = ["nr"]
splits = [40]
[sweep]
configs = [
    { asset = "portal", sensors = 2, hardware = { nonlinearity = 0.0, wire_ea = 1e12 } },
    { asset = "isotropic", hardware = { nonlinearity = 0.0, wire_ea = 1e12 } },
]
trials = 6
"#;

/// Predicted E_Spos against Monte Carlo on the bench (6 trials per layout,
/// each its own truth, poses and noise): the ratio within [0.85, 1.2] and
/// the ranking kept. The bench's RMS over the trials is compared, as the
/// prediction is one (seed 3: 0.99 portal 2, 0.97 isotropic). Against the
/// trials' mean, on five seeds (3, 103, …, 403): portal 2 1.04–1.11,
/// isotropic 0.96–1.03; without the systematic terms the isotropic ratio
/// is 0.76.
#[test]
fn prediction_matches_the_bench_and_ranks_the_layouts_alike() {
    let dir = fixtures::scratch("predict-vs-bench");
    let path = dir.join("case.toml");
    std::fs::write(&path, SMALL_CASE).unwrap();
    let loaded = scenario::load(Some(&path), &[], None).unwrap();
    let jobs = pipeline::sweep_jobs(&loaded, false);
    // Two threads, as the machine has two cores: half the trials each.
    let trials: Vec<pipeline::Trial> = std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .chunks(jobs.len().div_ceil(2))
            .map(|part| {
                let loaded = &loaded;
                s.spawn(move || {
                    part.iter()
                        .map(|&(c, t, seed)| pipeline::trial(loaded, c, t, seed).unwrap())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let opts = PredictOptions {
        compensation_residual: 0.0,
        trials: 6,
        map: None,
        systematics: Systematics::ALL,
    };
    let predicted = prediction::predict_scenario(&loaded, &opts).unwrap();
    let mut bench = Vec::new();
    for (c, cfg) in predicted.configs.iter().enumerate() {
        let e: Vec<f64> = trials
            .iter()
            .filter(|t| t.config == c)
            .map(|t| t.after[0].e_spos)
            .collect();
        assert_eq!(e.len(), 6);
        let rms = (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
        let p = cfg.splits[0].e_spos_all;
        let ratio = p / rms;
        println!(
            "{} {}: bench RMS {:.4} mm over {} trials, predicted {:.4} mm, ratio {ratio:.3}",
            cfg.rig,
            cfg.sensors,
            rms * 1e3,
            e.len(),
            p * 1e3
        );
        assert!(
            (0.85..=1.2).contains(&ratio),
            "{} {}: predicted {p:.4e} m against the bench's {rms:.4e} m (ratio {ratio:.3})",
            cfg.rig,
            cfg.sensors
        );
        bench.push((rms, p));
    }
    // The ranking: the isotropic rig better than the two-sensor portal, on both.
    assert!(
        bench[1].0 < bench[0].0 && bench[1].1 < bench[0].1,
        "{bench:?}"
    );
    // Without the systematic terms the prediction misses the bench by far:
    // the check can fail.
    let none = PredictOptions {
        systematics: Systematics::NONE,
        ..opts
    };
    let noise_only = prediction::predict_scenario(&loaded, &none).unwrap();
    let iso = noise_only.configs[1].splits[0].e_spos_all / bench[1].0;
    println!("isotropic, noise only: ratio {iso:.3}");
    assert!(iso < 0.85, "noise-only ratio {iso:.3}");
    let _ = std::fs::remove_dir_all(&dir);
}
