//! The laser-tracker rig: its asset, the identifier on point readings
//! (closed loop, noise-free and noisy, N–R and the EKF), identifiability.

use crate::fixtures::{drawn, model, simulate, subset};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use wirecal::identify::evaluate::{self, Alignment, WorldFrame};
use wirecal::identify::{self, Estimator, Measurements, NewtonOptions, Settings};
use wirecal::model::poses::{self, Pose};
use wirecal::model::{Model, ParamKind};
use wirecal::truth::{self, Perturbation};

/// `clean` tracker readings with the instrument's noise model, from `seed`.
fn tracker_noise(model: &Model, clean: &[f64], seed: u64) -> Vec<f64> {
    let hw = model.rig().tracker.as_ref().unwrap().hardware;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let unit = Normal::new(0.0, 1.0).unwrap();
    clean
        .chunks(3)
        .flat_map(|c| {
            let y = nalgebra::Vector3::new(c[0], c[1], c[2]);
            let z = [0; 3].map(|_| unit.sample(&mut rng));
            let n = hw.perturb(&y, z);
            [n.x, n.y, n.z]
        })
        .collect()
}

#[test]
fn tracker_asset_has_the_pose_and_reflector_parameters() {
    let m = model("tracker", None);
    let t = m.rig().tracker.as_ref().unwrap();
    assert_eq!(m.n_sensors(), 0);
    assert_eq!(m.n_readings(), 9);
    assert_eq!(m.n_params(), 30 + 6 + 9);
    let names: Vec<&str> = m.names()[30..].iter().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "T.x", "T.y", "T.z", "T.alpha", "T.beta", "T.gamma", "R1.x", "R1.y", "R1.z", "R2.x",
            "R2.y", "R2.z", "R3.x", "R3.y", "R3.z"
        ]
    );
    assert_eq!(m.layout().kind(33), ParamKind::GroundRotation);
    assert_eq!(m.layout().kind(30), ParamKind::Ground);
    assert_eq!(m.layout().kind(36), ParamKind::Gripper);
    // The datasheet's figures (Leica AT500, half the MPE).
    assert_eq!(t.hardware.distance_sigma, 5e-6);
    assert_eq!(t.hardware.acceptance_deg, 30.0);
    // At nominal, a reading is the reflector seen from the tracker: its
    // world position, by the chain, mapped into the tracker frame by hand.
    let x = m.nominal_params();
    let q = m.rig().home;
    let r = wirecal::kinematics::readings(&m, &x, &q);
    let p = wirecal::kinematics::tool_frame(&m, &x, &q).point(&m.rig().gripper[0].xyz);
    let d = p - t.pose.p;
    // Yaw 180°: tracker x = −world x, y = −world y, z = world z.
    assert!((r[0] + d.x).abs() < 1e-15 && (r[1] + d.y).abs() < 1e-15);
    assert!((r[2] - d.z).abs() < 1e-15);
}

/// Calibration and control poses in the shared workspace.
fn pose_sets(model: &Model) -> (Vec<Pose>, Vec<Pose>) {
    (
        poses::uniform(&model.rig().workspace, 60, 1),
        poses::uniform(&model.rig().workspace, 30, 2),
    )
}

fn settings(estimator: Estimator) -> Settings {
    Settings {
        estimator,
        ..Settings::default()
    }
}

#[test]
fn noise_free_tracker_readings_identify_the_truth_by_nr_and_ekf() {
    let model = model("tracker", None);
    let x_true = truth::draw(&model, &Perturbation::DEFAULT, 42);
    let (cal, ctl) = pose_sets(&model);
    let r = simulate(&model, &x_true, &cal);
    // N–R reaches the rounding floor (measured 2.2e-15 m). The iterated EKF,
    // told the tracker's σ (told 0, it diverges), stops where its prior and
    // its pass tolerance leave it: measured 2.6e-7 m, 2.9e-6 rad aligned.
    for (estimator, tol) in [
        (Estimator::NewtonRaphson, 1e-12),
        (Estimator::IteratedEkf, 1e-5),
    ] {
        let s = settings(estimator);
        let id = identify::identify(&model, &cal, &r, &s).unwrap();
        let est = &id.estimate.params;
        let data = Measurements {
            poses: &cal,
            readings: &r,
        };
        let et = evaluate::transducer_errors(&model, est, &data);
        let a = evaluate::align(&model, est, &x_true, &cal, WorldFrame::RigPoints);
        let pe = evaluate::pose_errors(&model, est, &x_true, &ctl, &a);
        println!(
            "{estimator}: E_T {:.2e} m, aligned pose max {:.2e} m {:.2e} rad",
            et.max, pe.position_max, pe.rotation_max
        );
        assert!(et.max <= tol, "{estimator}: E_T {et:?}");
        assert!(pe.position_max <= tol, "{estimator}: {pe:?}");
        assert!(pe.rotation_max <= tol, "{estimator}: {pe:?}");
        let raw = evaluate::pose_errors(&model, est, &x_true, &ctl, &Alignment::none());
        assert!(
            raw.position_rms > 1e-5,
            "{estimator}: the gauge shows raw: {raw:?}"
        );
    }
}

/// The identifiable count on a tracker rig, and the null space by name: see
/// `docs/identifiability.md` for the count (30 + 6 + 3n − 6 − 6 = 33 for n = 3).
#[test]
fn tracker_identifiability_counts_and_names_the_gauge() {
    let model = model("tracker", None);
    let (cal, _) = pose_sets(&model);
    let a = crate::fixtures::analyse(&model, &cal, "robot,gripper,dl,ground,tool");
    let n = model.n_params();
    println!("rank {} of {n}; fixed {:?}", a.rank, a.fixed_names());
    for c in &a.null_space {
        println!("  {:?}: {:?}", c.gauge, c.terms);
    }
    assert_eq!(n, 45);
    assert_eq!(a.rank, 33, "rank {} of {n}", a.rank);
    assert_eq!(a.selected.len(), 33);
    assert_eq!(
        a.fixed_names(),
        [
            "a7", "b7", "c7", "alpha7", "beta7", "gamma7", "T.x", "T.y", "T.z", "T.alpha",
            "T.beta", "T.gamma"
        ]
    );
    // The tracker's pose trades against the robot's base axes (the world
    // gauge: where the robot stands in the tracker's frame), the gripper
    // frame's six against the reflectors (the gripper gauge).
    use wirecal::identify::Gauge;
    let world = a
        .null_space
        .iter()
        .filter(|c| c.gauge == Gauge::WorldFrame)
        .count();
    let grip = a
        .null_space
        .iter()
        .filter(|c| c.gauge == Gauge::GripperFrame)
        .count();
    assert_eq!((world, grip), (6, 6), "{:?}", a.null_space);
}

/// With the instrument's noise, the estimates scatter about the truth (in the
/// identifier's gauge: the noise-free estimate) as their reported σ says:
/// RMS(error/σ) over 20 seeds in [0.8, 1.25], for N–R and for the EKF.
/// 30 poses (270 readings for 33 unknowns) keep it cheap for CI.
#[test]
fn noisy_tracker_estimates_scatter_as_their_reported_sigma() {
    let model = model("tracker", None);
    let (_, cal, clean) = drawn(&model, 5, 30, 3);
    let sel = subset(&model, &cal);
    let reference = identify::newton_raphson(
        &model,
        &Measurements {
            poses: &cal,
            readings: &clean,
        },
        &sel,
        &NewtonOptions::default(),
    )
    .unwrap();
    for estimator in [Estimator::NewtonRaphson, Estimator::IteratedEkf] {
        let (mut z2, mut count) = (0.0, 0usize);
        for seed in 0..20 {
            let r = tracker_noise(&model, &clean, 100 + seed);
            let id = identify::identify(&model, &cal, &r, &settings(estimator)).unwrap();
            // The same subset, analysed at the tracker's registration
            // (its pivoting order may differ), nothing held as weak.
            let mut found = id.estimate.subset.clone();
            found.sort_unstable();
            let mut want = sel.clone();
            want.sort_unstable();
            assert_eq!(found, want);
            let est = id.estimate;
            for (k, &i) in est.subset.iter().enumerate() {
                let z = (est.params[i] - reference.params[i]) / est.std_dev[k];
                z2 += z * z;
                count += 1;
            }
        }
        let rms = (z2 / count as f64).sqrt();
        println!("{estimator}: RMS(error/σ) = {rms:.4} over 20 seeds");
        assert!(
            (0.8..=1.25).contains(&rms),
            "{estimator}: RMS(error/σ) = {rms}"
        );
    }
}

/// The ideal bench (rigid joints, no gravity, no noise) reads the tracker at
/// the model's readings at the true parameters; a wrist turned 50° away
/// faces the reflectors outside their ±30° cone, reported with the reason.
#[test]
fn ideal_bench_sights_the_reflectors_as_the_model_and_reports_the_cone() {
    use wirecal::bench::{Bench, Infeasible, Outcome, PhysicsConfig};
    use wirecal::truth::Truth;
    let model = model("tracker", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 5);
    let mut bench = Bench::new(&model, &truth, &PhysicsConfig::ideal(), 9).unwrap();
    let mut worst: f64 = 0.0;
    let mut measured = 0;
    for q in poses::uniform(&model.rig().workspace, 12, 21) {
        let v = bench.visit(&q).unwrap();
        if let Outcome::Measured(r) = &v.outcome {
            let m = wirecal::kinematics::readings(&model, &truth.params, &q);
            assert_eq!(r.metres.len(), 9);
            for (a, b) in r.metres.iter().zip(&m) {
                worst = worst.max((a - b).abs());
            }
            measured += 1;
        }
    }
    println!("worst |bench − model| = {worst:.3e} m over {measured} poses");
    // The wire rigs' workspace tilts the gripper up to ~50° off the beam:
    // measured 4 of these 12 poses inside every reflector's ±30° cone.
    assert!(measured >= 3, "{measured} of 12 poses seen");
    // As for wires, the joints' constraint solver settles to ~1e-11 m.
    assert!(worst <= 1e-10, "{worst:e} m");
    let mut q = model.rig().home;
    q[4] = 50f64.to_radians();
    let v = bench.visit(&q).unwrap();
    let Outcome::Infeasible(why) = &v.outcome else {
        panic!("a reflector 50° off the beam was read: {:?}", v.outcome);
    };
    assert!(
        why.iter()
            .all(|r| matches!(r, Infeasible::OutsideAcceptance { .. }))
            && why.len() == 3,
        "{why:?}"
    );
    let text = why[0].to_string();
    assert!(text.contains("past its 30.0° acceptance"), "{text}");
}

/// A wall between the tracker and the robot blocks the beam at home (parry),
/// and the bench refuses to start, naming the reflector and the shape.
#[test]
fn a_shape_on_the_beam_blocks_the_tracker() {
    use wirecal::bench::{Bench, PhysicsConfig};
    use wirecal::model::Rig;
    use wirecal::model::Robot;
    use wirecal::truth::Truth;
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/rigs/tracker.toml"),
    )
    .unwrap();
    let wall =
        "\n[[structure]]\ncuboid = { center = [2.0, 0.0, 0.9], half_extents = [0.02, 0.5, 0.5] }\n";
    let path = crate::fixtures::scratch("tracker-wall").join("wall.toml");
    std::fs::write(&path, format!("{text}{wall}")).unwrap();
    let model = Model::new(
        Robot::load("doghi").unwrap(),
        Rig::load(path.to_str().unwrap()).unwrap(),
    );
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 5);
    let err = Bench::new(&model, &truth, &PhysicsConfig::ideal(), 9)
        .err()
        .expect("a blocked beam at home must stop the bench")
        .to_string();
    assert!(
        err.contains("the beam to reflector R1 is blocked by support structure shape 2"),
        "{err}"
    );
}

/// The points CSV reads back to the same bits, and its errors name the
/// file, the line (and column) and what was expected.
#[test]
fn points_csv_round_trips_and_names_bad_places() {
    use wirecal::log::points_csv::{HEADER, parse_csv, to_csv};
    let model = model("tracker", None);
    let (_, set, r) = drawn(&model, 3, 5, 4);
    let index = [0, 2, 3, 7, 9];
    let text = to_csv(&model, &index, &set, &r).unwrap();
    assert!(text.starts_with(HEADER));
    assert_eq!(text.lines().count(), 1 + 5 * 3);
    let file = std::path::Path::new("points.csv");
    let back = parse_csv(file, &text, &model).unwrap();
    assert_eq!(back.index, index);
    assert_eq!(back.poses, set);
    assert_eq!(back.readings, r);
    // Rows of a pose in another reflector order read the same.
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(1, 3);
    let swapped = parse_csv(file, &lines.join("\n"), &model).unwrap();
    assert_eq!(swapped.readings, r);
    let bad = |t: &str| parse_csv(file, t, &model).unwrap_err().to_string();
    let dropped: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("2,") || !l.contains(",R2,"))
        .collect();
    // A reflector not seen has no row: the pose keeps the others.
    let partial = parse_csv(file, &dropped.join("\n"), &model).unwrap();
    assert_eq!(partial.index, index);
    assert!(
        partial.readings[3 * 3 + 3..3 * 3 + 6]
            .iter()
            .all(|v| v.is_nan())
    );
    assert_eq!(partial.readings[..3 * 3 + 3], r[..3 * 3 + 3]);
    let e = bad(&text.replacen(",R1,", ",R9,", 1));
    assert!(
        e.contains("line 2, column 8") && e.contains("R1, R2, R3"),
        "{e}"
    );
    let e = bad(&format!("{HEADER}\n0,0,0,0,0,0,x,R1,1,2,3\n"));
    assert!(
        e.contains("line 2, column 7") && e.contains("finite"),
        "{e}"
    );
    let e = bad(&format!("{text}0,0,0,0,0,0,0,R1,1,2,3\n"));
    assert!(e.contains("increasing order"), "{e}");
    let e = bad("pose,q1\n");
    assert!(
        e.contains("line 1") && e.contains("expected the header"),
        "{e}"
    );
}

/// A scenario run on the tracker rig, as a user makes it: the log's
/// `/tracker/points` hold exactly the bench's readings (against `points.csv`,
/// written from the visits by another path), replay identifies from them to
/// the run's figures, `wirecal import` of the CSV replays to the same data,
/// and a cut or damaged log yields the poses it holds whole, no more.
#[test]
fn a_tracker_run_logs_replays_imports_and_survives_a_cut() {
    use crate::fixtures::{scratch, small_run, wirecal};
    use std::path::Path;
    use wirecal::log::{WindowOptions, points_csv, read_log, replay_file};
    let dir = scratch("tracker-run");
    let out = dir.join("run");
    let (ok, err) = small_run(
        &out,
        &[
            "rig.asset=\"tracker\"",
            "rig.compensation=\"none\"",
            "poses.count=16",
            "targets.count=0",
            "identification.algorithms=[\"nr\"]",
            "outputs.rrd=false",
            "outputs.plots=false",
            "outputs.iso9283=false",
        ],
    );
    assert!(ok, "{err}");
    let model = model("tracker", None);
    let text = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let csv = points_csv::parse_csv(&out.join("points.csv"), &text, &model).unwrap();
    let log = out.join("log.mcap");
    let replay = replay_file(&log, &WindowOptions::default()).unwrap();
    assert!(replay.warnings.is_empty(), "{:?}", replay.warnings);
    assert!(csv.poses.len() >= 5, "{} of 16 poses seen", csv.poses.len());
    assert_eq!(replay.poses, csv.poses);
    // The same bits, NaN (a reflector not seen) included.
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&replay.readings), bits(&csv.readings));
    let (measured, infeasible) = {
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        (
            r["poses"].as_u64().unwrap() as usize,
            r["infeasible"].as_array().unwrap().len(),
        )
    };
    assert_eq!((measured, measured + infeasible), (csv.poses.len(), 16));
    // Replay identifies from the log to the run's figures, to the bit.
    let rep = dir.join("replay");
    let (ok, _, err) = wirecal(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let e_t = |d: &Path| -> f64 {
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
        r["splits"][0]["runs"][0]["calibration"]["rms"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(e_t(&rep), e_t(&out));
    // The CSV imported as a real tracker's gives the same poses and points.
    let imported = dir.join("imported.mcap");
    let (ok, stdout, err) = wirecal(&[
        "import",
        out.join("points.csv").to_str().unwrap(),
        "--robot",
        "doghi",
        "--rig",
        "tracker",
        "-o",
        imported.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains(&format!("{} poses of tracker points", csv.poses.len())));
    let back = replay_file(&imported, &WindowOptions::default()).unwrap();
    assert_eq!(back.poses, csv.poses);
    assert_eq!(bits(&back.readings), bits(&csv.readings));
    assert!(back.log.truth.is_none());
    // Cut anywhere: whole poses only, the first ones, and the cut is named.
    let bytes = std::fs::read(&log).unwrap();
    let full = read_log(&bytes, &log).unwrap().points;
    // Compared as bits: a reflector not seen is NaN in both.
    let key = |p: &[wirecal::log::PointReading]| -> Vec<(u64, usize, Vec<u64>)> {
        p.iter()
            .map(|r| (r.t_ns, r.pose, bits(&r.readings)))
            .collect()
    };
    for k in 1..8 {
        let cut = bytes.len() * k / 8;
        let l = read_log(&bytes[..cut], &log).unwrap();
        assert!(l.points.len() <= full.len());
        assert_eq!(key(&l.points), key(&full[..l.points.len()]), "cut at {cut}");
        assert!(
            l.warnings.iter().any(|w| w.contains("cut")),
            "{:?}",
            l.warnings
        );
    }
    // A damaged byte in mid-file costs at most the chunk (pose) holding it.
    let mut damaged = bytes.clone();
    damaged[bytes.len() / 2] ^= 0x5a;
    let l = read_log(&damaged, &log).unwrap();
    assert!(
        l.points.len() + 1 >= full.len(),
        "{} of {}",
        l.points.len(),
        full.len()
    );
    let all = key(&full);
    assert!(key(&l.points).iter().all(|p| all.contains(p)));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// What a tracker rig does not take says so, naming the file: wire-sensor
/// keys in a scenario, and the wire import's flags.
#[test]
fn a_tracker_rig_refuses_wire_keys_with_the_place() {
    use crate::fixtures::{scratch, small_run, wirecal};
    let dir = scratch("tracker-refuse");
    for (set, key) in [
        ("rig.sensors=3", "no wire sensors to keep"),
        (
            "rig.compensation=\"bench\"",
            "`compensation` is for wire sensors",
        ),
        (
            "rig.hardware={ repeatability = 1e-5 }",
            "`hardware` is for wire sensors",
        ),
    ] {
        let mut more = vec!["rig.asset=\"tracker\"", set];
        if !set.starts_with("rig.compensation") {
            more.push("rig.compensation=\"none\"");
        }
        let (ok, err) = small_run(&dir.join("out"), &more);
        assert!(
            !ok && err.contains("default.toml") && err.contains(key),
            "{set}: {err}"
        );
    }
    let (ok, _, err) = wirecal(&[
        "import",
        "points.csv",
        "--robot",
        "doghi",
        "--rig",
        "tracker",
        "--sensors",
        "2",
        "-o",
        dir.join("x.mcap").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("--sensors") && err.contains("are for wire rigs"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
