//! The accuracy prediction (design::predict) against an independent
//! computation: the sample statistics of many identifications from
//! model-made readings with the budget's noise drawn in, each estimated by
//! Newton–Raphson and scored by the evaluation's own (nonlinear) alignment.

use crate::fixtures;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use wirecal::design::predict::{self, NoiseBudget};
use wirecal::design::systematic::Systematics;
use wirecal::identify::evaluate::{self, WorldFrame};
use wirecal::identify::{self, Measurements, Settings};
use wirecal::kinematics;
use wirecal::model::poses::{self, Pose};
use wirecal::model::{JointKind, Model, Rig, Robot};
use wirecal::study::prediction::{self, PredictOptions};
use wirecal::truth::{self, Perturbation};

fn budget() -> NoiseBudget {
    NoiseBudget {
        reading_sigma: 1e-4,
        resolution: 5e-5,
        compensation_residual: 2e-5,
        joint_sigma: vec![3.8e-4, 3.8e-4, 3.8e-4, 1e-3, 1e-3, 1e-3],
        lost_motion: vec![3.7e-3, 3.7e-3, 3.7e-3, 7.2e-3, 7.2e-3, 7.2e-3],
    }
}

/// [`budget`]'s figures for any arm: the last three joints of an arm of
/// more than three get the 6R wrist's, the other revolute joints the 6R
/// arm's, a prismatic joint `prismatic` (σ, lost motion; m).
fn budget_for(robot: &Robot, prismatic: (f64, f64)) -> NoiseBudget {
    let n = robot.joints.len();
    let six = budget();
    let per = |of: &[f64], p: f64| -> Vec<f64> {
        (0..n)
            .map(|j| match robot.joints[j].kind {
                JointKind::Prismatic => p,
                JointKind::Revolute if n > 3 && j >= n - 3 => of[5],
                JointKind::Revolute => of[0],
            })
            .collect()
    };
    NoiseBudget {
        joint_sigma: per(&six.joint_sigma, prismatic.0),
        lost_motion: per(&six.lost_motion, prismatic.1),
        ..six
    }
}

/// Mean over `trials` of E_T² (calibration, control) and E_Spos², E_Srot²
/// (calibration set, best-fit alignment over all poses) from noisy model-made
/// identifications, each of a true model drawn from the prior (what the
/// prediction averages over: the parameters held as weak are off by it).
fn monte_carlo(rig: &str, sensors: Option<usize>, n_cal: usize, n_ctl: usize, trials: usize) {
    let model = fixtures::model(rig, sensors);
    let label = format!("{rig} {sensors:?}");
    monte_carlo_on(&model, &budget(), &label, (n_cal, n_ctl), trials, 1.5);
}

/// As [`monte_carlo`], for any `model` and budget `b`, `label` naming it;
/// at most `apart_max` parameters between the identifier's and the
/// prediction's held sets on average.
fn monte_carlo_on(
    model: &Model,
    b: &NoiseBudget,
    label: &str,
    (n_cal, n_ctl): (usize, usize),
    trials: usize,
    apart_max: f64,
) {
    let model = model.clone();
    let all = poses::uniform(&model.rig().workspace, n_cal + n_ctl, 7);
    let (cal, ctl) = all.split_at(n_cal);
    let b = b.clone();
    let settings = Settings::default();
    let p = predict::predict(&model, cal, ctl, &b, &settings).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let unit = Normal::new(0.0, 1.0).unwrap();
    let (mut et_cal, mut et_ctl, mut pos, mut rot) = (0.0, 0.0, 0.0, 0.0);
    let sorted = |v: &[usize]| {
        let mut v = v.to_vec();
        v.sort_unstable();
        v
    };
    let (mut same, mut apart) = (0, 0);
    for trial in 0..trials {
        let x_true = truth::draw(&model, &Perturbation::DEFAULT, 11 + trial as u64);
        let mut readings = Vec::new();
        for q in &all {
            // The visit's joint offset: repeatability plus a half band of random sign.
            let qt = Pose::from_fn(q.len(), |j| {
                let side = if rng.random::<bool>() { 0.5 } else { -0.5 };
                q[j] + b.joint_sigma[j] * unit.sample(&mut rng) + side * b.lost_motion[j]
            });
            for r in kinematics::readings(&model, &x_true, &qt) {
                let e = (b.reading_sigma.powi(2) + b.compensation_residual.powi(2)).sqrt()
                    * unit.sample(&mut rng)
                    + b.resolution * (rng.random::<f64>() - 0.5);
                readings.push(r + e);
            }
        }
        let m = model.n_sensors();
        let id = identify::identify(&model, cal, &readings[..n_cal * m], &settings).unwrap();
        assert_eq!(
            id.analysis.selected.len(),
            p.subset().len() + p.held().len()
        );
        let (found, want) = (sorted(&id.selection.selected), sorted(p.subset()));
        if found == want {
            same += 1;
        }
        apart += found.iter().filter(|i| !want.contains(i)).count()
            + want.iter().filter(|i| !found.contains(i)).count();
        let est = &id.estimate.params;
        let ctl_data = Measurements {
            poses: ctl,
            readings: &readings[n_cal * m..],
        };
        let cal_data = Measurements {
            poses: cal,
            readings: &readings[..n_cal * m],
        };
        et_cal += evaluate::transducer_errors(&model, est, &cal_data)
            .rms
            .powi(2);
        et_ctl += evaluate::transducer_errors(&model, est, &ctl_data)
            .rms
            .powi(2);
        let a = evaluate::align(&model, est, &x_true, &all, WorldFrame::BestFit);
        let e = evaluate::pose_errors(&model, est, &x_true, cal, &a);
        pos += e.position_rms.powi(2);
        rot += e.rotation_rms.powi(2);
    }
    // The held set is the identifier's but where a parameter's predicted σ
    // sits near its prior (the pilot's σ varies by draw). Measured: 23 held
    // on the isotropic rig, the same in 62 of 150 trials, 0.96 parameters
    // apart on average; 16 on the two-sensor portal, 82 of 150, 0.46 apart.
    let apart = apart as f64 / trials as f64;
    println!(
        "{label}: {} held as weak, the identifier's choice in {same} of {trials} trials, {apart:.2} parameters apart on average",
        p.held().len()
    );
    assert!(apart <= apart_max, "{apart} parameters apart on average");
    let n = trials as f64;
    let ctl_p = p.control().unwrap();
    let checks = [
        ("E_T calibration", (et_cal / n).sqrt(), p.calibration().e_t),
        ("E_T control", (et_ctl / n).sqrt(), ctl_p.e_t),
        ("E_Spos", (pos / n).sqrt(), p.calibration().e_spos),
        ("E_Srot", (rot / n).sqrt(), p.calibration().e_srot),
    ];
    for (name, mc, pred) in checks {
        let ratio = pred / mc;
        println!("{label} {name}: Monte Carlo {mc:.4e}, predicted {pred:.4e}, ratio {ratio:.3}");
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "{label} {name}: predicted {pred:.4e} vs Monte Carlo {mc:.4e} (ratio {ratio:.3})"
        );
    }
}

/// Three gripper points: the gripper frame is aligned on the points.
#[test]
fn isotropic_prediction_matches_model_monte_carlo() {
    monte_carlo("isotropic", None, 40, 20, 150);
}

/// The seven-joint FR3 on its isotropic rig (assets/rigs/fr3-isotropic.toml),
/// with per-joint figures of seven joints: the same check and tolerance as
/// the 6R rigs'.
#[test]
fn seven_joint_prediction_matches_model_monte_carlo() {
    let model = fr3_isotropic();
    let b = budget_for(model.robot(), (0.0, 0.0));
    assert_eq!(b.joint_sigma.len(), 7);
    monte_carlo_on(&model, &b, "fr3 isotropic", (40, 20), 150, 1.5);
}

/// A prismatic chain: the UR5e on its floor track (assets/robots/ur5e-track.urdf,
/// its first joint prismatic along x, toward the nozzles) on its isotropic
/// rig (assets/rigs/ur5e-track-isotropic.toml, the track's workspace 0.375
/// to 1.125 m); the track's σ and lost motion in metres (20 µm and 50 µm,
/// ten times the bench's default for a prismatic joint). The figures within
/// the 6R rigs' 10 %; the identifier's held set is the predicted one but for
/// 1.58 parameters on average (measured; 19 held), so it is held to 2.
#[test]
fn prismatic_chain_prediction_matches_model_monte_carlo() {
    let root = env!("CARGO_MANIFEST_DIR");
    let robot = Robot::load(&format!("{root}/assets/robots/ur5e-track.urdf")).unwrap();
    assert_eq!(robot.joints[0].kind, JointKind::Prismatic);
    let rig = Rig::load(&format!("{root}/assets/rigs/ur5e-track-isotropic.toml")).unwrap();
    assert_eq!(rig.workspace[0], (0.375, 1.125));
    let model = Model::try_new(robot, rig).unwrap();
    let b = budget_for(model.robot(), (2e-5, 5e-5));
    assert_eq!((b.joint_sigma[0], b.lost_motion[0]), (2e-5, 5e-5));
    monte_carlo_on(&model, &b, "ur5e-track isotropic", (40, 20), 150, 2.0);
}

/// The FR3 on its isotropic rig.
fn fr3_isotropic() -> Model {
    let root = env!("CARGO_MANIFEST_DIR");
    let robot = Robot::load(&format!("{root}/assets/robots/fr3.toml")).unwrap();
    let rig = Rig::load(&format!("{root}/assets/rigs/fr3-isotropic.toml")).unwrap();
    Model::try_new(robot, rig).unwrap()
}

/// A budget whose per-joint figures are not one per joint of the model is
/// refused naming the key, both lengths and the robot (a six-joint budget
/// on the FR3, a seven-joint one on DOGHI); the map takes any two different
/// joints of the robot and names it past them.
#[test]
fn a_budget_of_another_joint_count_and_a_map_past_the_joints_are_refused() {
    let fr3 = fr3_isotropic();
    let cal = poses::uniform(&fr3.rig().workspace, 40, 3);
    let six = budget();
    let e = predict::predict(&fr3, &cal, &[], &six, &Settings::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("joint_sigma: expected 7 values (one per joint of robot `fr3`), found 6"),
        "{e}"
    );
    let seven = NoiseBudget {
        joint_sigma: vec![1e-4; 7],
        ..six.clone()
    };
    let e = predict::predict(&fr3, &cal, &[], &seven, &Settings::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("lost_motion: expected 7 values (one per joint of robot `fr3`), found 6"),
        "{e}"
    );
    let doghi = fixtures::model("isotropic", None);
    let on_doghi = budget_for(fr3.robot(), (0.0, 0.0));
    let e = predict::predict(
        &doghi,
        &poses::uniform(&doghi.rig().workspace, 40, 3),
        &[],
        &on_doghi,
        &Settings::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("expected 6 values (one per joint of robot `doghi-standin`), found 7"),
        "{e}"
    );
    let p = predict::predict(&fr3, &cal, &[], &on_doghi, &Settings::default()).unwrap();
    let map = predict::error_map(&fr3, &p, 5, 6, 3).unwrap();
    assert_eq!(map.position.len(), 9);
    let mut q = fr3.rig().home;
    q[5] = fr3.rig().workspace[5].1;
    q[6] = fr3.rig().workspace[6].1;
    assert_eq!(map.position[8], p.at(&fr3, &q).position);
    let e = predict::error_map(&fr3, &p, 6, 7, 3)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("in 1..=7 (the joints of robot `fr3`)") && e.contains("joints 7 and 8"),
        "{e}"
    );
}

/// Two gripper points: the gripper frame is fitted over the poses.
#[test]
fn two_sensor_portal_prediction_matches_model_monte_carlo() {
    monte_carlo("portal", Some(2), 60, 20, 150);
}

/// The map at a grid point is the prediction at that joint vector, and a
/// larger budget predicts a larger error (linear in the noise's σ).
#[test]
fn map_points_are_predictions_and_scale_with_noise() {
    let model = fixtures::model("isotropic", None);
    let cal = poses::uniform(&model.rig().workspace, 40, 3);
    let b = budget();
    // A stated reading σ of 0 holds nothing: the errors are the noise's alone.
    let settings = Settings {
        noise_sigma: Some(0.0),
        ..Settings::default()
    };
    let p = predict::predict(&model, &cal, &[], &b, &settings).unwrap();
    assert!(p.held().is_empty());
    let map = predict::error_map(&model, &p, 1, 2, 5).unwrap();
    assert_eq!(map.position.len(), 25);
    let mut q = model.rig().home;
    q[1] = model.rig().workspace[1].1;
    q[2] = model.rig().workspace[2].0;
    assert_eq!(map.position[4], p.at(&model, &q).position);
    let double = NoiseBudget {
        reading_sigma: 2.0 * b.reading_sigma,
        resolution: 2.0 * b.resolution,
        compensation_residual: 2.0 * b.compensation_residual,
        joint_sigma: b.joint_sigma.iter().map(|s| 2.0 * s).collect(),
        lost_motion: b.lost_motion.iter().map(|s| 2.0 * s).collect(),
    };
    let p2 = predict::predict(&model, &cal, &[], &double, &settings).unwrap();
    let r = p2.calibration().e_spos / p.calibration().e_spos;
    assert!((r - 2.0).abs() < 1e-9, "ratio {r}");
    assert!(predict::error_map(&model, &p, 1, 1, 5).is_err());
    let bad = NoiseBudget {
        reading_sigma: f64::NAN,
        ..b.clone()
    };
    assert!(predict::predict(&model, &cal, &[], &bad, &Settings::default()).is_err());
}

/// `wirecal predict` writes its files and refuses bad flags with a sentence.
#[test]
fn predict_command_writes_the_figures_and_the_map() {
    let out = fixtures::scratch("predict-cli");
    let dir = out.to_str().unwrap();
    let (ok, stdout, stderr) = fixtures::wirecal(&["predict", "--map-points", "8", "--out", dir]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("E_Spos cal [mm]"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("prediction.json")).unwrap())
            .unwrap();
    assert_eq!(json["schema"], "wirecal.prediction/1");
    let spos = json["configs"][0]["splits"][0]["calibration"]["e_spos"]
        .as_f64()
        .unwrap();
    // Measured 0.9715 mm (and the control set's E_T 1.0201 mm) on the
    // default scenario's poses drawn reachable from home: within 10 %.
    assert!((spos / 0.9715e-3 - 1.0).abs() < 0.1, "{spos}");
    let ctl = &json["configs"][0]["splits"][0]["control"];
    assert!(
        (ctl["e_t"].as_f64().unwrap() / 1.0201e-3 - 1.0).abs() < 0.1,
        "{ctl}"
    );
    assert_eq!(
        json["configs"][0]["map"]["position"]
            .as_array()
            .unwrap()
            .len(),
        64
    );
    let svg = std::fs::read_to_string(out.join("prediction-map-1.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // Joint axes in degrees with round ticks, the split named, no seams.
    assert!(svg.contains("q2 [°]") && svg.contains("q3 [°]"), "{svg}");
    assert!(svg.contains("calibrated on") && svg.contains("crispEdges"));
    assert!(svg.matches(r#"text-anchor="end">"#).count() >= 3);
    for (flag, value, says) in [
        ("--map-joints", "2,2", "two different joints"),
        ("--map-points", "1", "at least 2 points"),
        ("--trials", "0", "at least 1 pose set"),
        ("--compensation-residual-mm", "-1", "non-negative"),
        ("--systematics", "lost-motion,gears", "`gears`"),
    ] {
        let arg = format!("{flag}={value}");
        let (ok, _, stderr) = fixtures::wirecal(&["predict", &arg, "--out", dir]);
        assert!(!ok && stderr.contains(says), "{flag} {value}: {stderr}");
    }
}

/// `wirecal predict` on the seven-joint FR3 and its rig (the default
/// scenario with `robot.asset` and `rig.asset` set): exit 0, prediction.json
/// the library's prediction of that scenario, a budget of seven joints, the
/// map over joints 6 and 7; joints 7 and 8 are refused naming the robot and
/// its seven joints (exit 2).
#[test]
fn predict_command_takes_a_seven_joint_arm() {
    let root = env!("CARGO_MANIFEST_DIR");
    let sets = [
        format!("robot.asset={root}/assets/robots/fr3.toml"),
        format!("rig.asset={root}/assets/rigs/fr3-isotropic.toml"),
    ];
    let out = fixtures::scratch("predict-fr3");
    let dir = out.to_str().unwrap();
    let mut args = vec!["predict"];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let ok_args = [
        &args[..],
        &["--map-joints", "6,7", "--map-points", "8", "--out", dir],
    ]
    .concat();
    let (code, stdout, stderr) = fixtures::wirecal_code(&ok_args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("fr3-isotropic.toml | 6 |"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("prediction.json")).unwrap())
            .unwrap();
    let loaded = wirecal::study::scenario::load(None, &sets, None).unwrap();
    let opts = PredictOptions {
        compensation_residual: 0.0,
        trials: 1,
        map: Some((5, 6, 8)),
        systematics: Systematics::ALL,
    };
    let lib = prediction::predict_scenario(&loaded, &opts).unwrap();
    assert_eq!(json, serde_json::to_value(&lib).unwrap());
    let cfg = &json["configs"][0];
    assert_eq!(cfg["budget"]["joint_sigma"].as_array().unwrap().len(), 7);
    assert_eq!(cfg["map"]["joints"], serde_json::json!([5, 6]));
    let e_spos = cfg["splits"][0]["calibration"]["e_spos"].as_f64().unwrap();
    assert!(e_spos > 1e-4 && e_spos < 1e-2, "{e_spos}");
    let svg = std::fs::read_to_string(out.join("prediction-map-1.svg")).unwrap();
    assert!(svg.contains("q6 [°]") && svg.contains("q7 [°]"), "{svg}");
    let bad_args = [&args[..], &["--map-joints", "7,8", "--out", dir]].concat();
    let (code, _, stderr) = fixtures::wirecal_code(&bad_args);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("expected two different joints in 1..=7 (the joints of robot `fr3`)")
            && stderr.contains("found joints 7 and 8"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// `--rrd`: the map as a point cloud with the viz feature; without it, an
/// error that says how to get one (tools/check_rrd.sh --verify reads the file).
#[test]
fn predict_command_records_the_map_in_rerun_with_viz_only() {
    let out = fixtures::scratch("predict-rrd");
    let rrd = out.join("map.rrd");
    let (ok, _, stderr) = fixtures::wirecal(&[
        "predict",
        "--map-points",
        "8",
        "--out",
        out.to_str().unwrap(),
        "--rrd",
        rrd.to_str().unwrap(),
    ]);
    if cfg!(feature = "viz") {
        assert!(ok, "{stderr}");
        assert!(std::fs::metadata(&rrd).unwrap().len() > 0);
    } else {
        assert!(!ok && stderr.contains("`viz` feature"), "{stderr}");
        assert!(!rrd.exists());
    }
}
