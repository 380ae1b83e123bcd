//! The bench's realism effects (docs/sensors.md), each against a closed form: the
//! readings' white noise in time under replay's window averages, and the
//! sensors' gain error as the slide and the identifier see it.

use crate::fixtures::{metadata, model, model_with, visit_all};
use nalgebra::DVector;
use std::io::Cursor;
use std::path::Path;
use wirecal::bench::characterise::{self, Protocol};
use wirecal::bench::{Bench, PhysicsConfig};
use wirecal::kinematics;
use wirecal::log::{self, Origin, Recorder, WindowOptions, write_bench_run};
use wirecal::model::ParamKind;
use wirecal::model::SensorHardware;
use wirecal::model::poses::{self, Pose};
use wirecal::truth::{Perturbation, Truth};

/// Per-sample white noise σ_s on top of the per-visit repeatability σ_r:
/// replay's window means over `n` samples scatter from visit to visit by
/// `√(σ_s²/n + σ_r²)`, not by σ_r (perfect averaging) nor by `√(σ_s² + σ_r²)`
/// (the last sample alone).
#[test]
fn window_means_scatter_by_the_closed_form_of_white_noise_plus_repeatability() {
    let (sigma_s, sigma_r) = (5e-4, 1e-4);
    // A fine encoder (38 nm a count) and no play keep the quantisation and
    // the direction of arrival out of the scatter.
    let hw = SensorHardware {
        sample_noise: sigma_s,
        repeatability: sigma_r,
        hysteresis: 0.0,
        counts_per_rev: 4096 * 1000,
        ..SensorHardware::default()
    };
    let model = model_with("isotropic", hw);
    // The same arrival every time: no joint scatter or lost motion, steps not moves.
    let config = PhysicsConfig {
        joint_repeatability: vec![0.0; 6],
        lost_motion: vec![0.0; 6],
        moves: false,
        ..PhysicsConfig::default()
    };
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 3);
    let a = Pose::from([0.05, 0.1, -0.1, 0.1, 0.2, 0.0]);
    let b = Pose::from([0.05, 0.1, -0.1, 0.1, 0.25, 0.0]);
    let visits_at_a = 60;
    let set: Vec<Pose> = (0..2 * visits_at_a)
        .map(|k| if k % 2 == 0 { a } else { b })
        .collect();
    let mut bench = Bench::new(&model, &truth, &config, 5).unwrap();
    let (visits, samples) = visit_all(&mut bench, &set);
    let meta = metadata(Origin::Bench, config.sample_rate);
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta, true).unwrap();
    write_bench_run(&mut rec, &truth.params, &samples, &visits).unwrap();
    let bytes = rec.finish().unwrap().into_inner();
    let r = log::windows(
        log::read_log(&bytes, Path::new("noise.mcap")).unwrap(),
        &WindowOptions::default(),
    );
    assert_eq!(r.windows.len(), set.len(), "{:?}", r.warnings);
    // The first arrival at `a` comes from home, not from `b`: a transient of its own.
    let at_a: Vec<usize> = (2..set.len()).step_by(2).collect();
    // Pooled variance about each sensor's own mean over the visits of `a`.
    let ns = model.n_sensors();
    let (mut ss, mut dof) = (0.0, 0usize);
    for i in 0..ns {
        let x: Vec<f64> = at_a.iter().map(|&k| r.readings[k * ns + i]).collect();
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        ss += x.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
        dof += x.len() - 1;
    }
    // A window of n samples has the variance σ_s²/n + σ_r²; the pooled one averages 1/n.
    let n: Vec<usize> = at_a.iter().map(|&k| r.windows[k].samples).collect();
    let inv_n = n.iter().map(|&n| 1.0 / n as f64).sum::<f64>() / n.len() as f64;
    let measured = (ss / dof as f64).sqrt();
    let expected = (sigma_s * sigma_s * inv_n + sigma_r * sigma_r).sqrt();
    eprintln!(
        "{}–{} samples a window: σ of window means {measured:.4e} m, closed form {expected:.4e} m",
        n.iter().min().unwrap(),
        n.iter().max().unwrap()
    );
    // 348 degrees of freedom: the estimate's σ is 3.8 % of the figure.
    assert!(
        (measured / expected - 1.0).abs() < 0.12,
        "{measured:e} vs {expected:e}"
    );
    let last_sample = (sigma_s * sigma_s + sigma_r * sigma_r).sqrt();
    assert!(
        measured < 0.5 * last_sample,
        "{measured:e} vs {last_sample:e}"
    );
    assert!(measured > 1.2 * sigma_r, "{measured:e} vs {sigma_r:e}");
}

/// A drum radius off by `g` scales the readings by `1 + g`: on the slide the
/// error `m_ref − m_sensor` gains the linear term `−g·m_ref`.
#[test]
fn the_slide_sees_the_gain_error_as_a_linear_term() {
    let hw = SensorHardware {
        gain_sigma: 5e-4,
        repeatability: 0.0,
        hysteresis: 0.0,
        nonlinearity: 0.0,
        counts_per_rev: 4096 * 64,
        ..SensorHardware::default()
    };
    let with = model_with("isotropic", hw);
    let without = model_with(
        "isotropic",
        SensorHardware {
            gain_sigma: 0.0,
            ..hw
        },
    );
    let t = Truth::draw(&with, &Perturbation::DEFAULT, 4);
    let t0 = Truth::draw(&without, &Perturbation::DEFAULT, 4);
    assert!(t0.gain.iter().all(|g| *g == 0.0));
    // The geometry is the same in both truths; the zeroing offsets differ by
    // the gain's share of the home distance's error, `g·(L0 − d)`, microns.
    for k in 0..t.params.len() {
        let d = (t.params[k] - t0.params[k]).abs();
        match with.layout().kind(k) {
            ParamKind::ZeroOffset => assert!(d < 1e-5, "{}: {d:e}", with.names()[k]),
            _ => assert_eq!(d, 0.0, "{}", with.names()[k]),
        }
    }
    let p = Protocol::default();
    // The cubic sensor and a quadratic one (the curve is off here, the drum's
    // own kind decides nothing else).
    for i in [0, 3] {
        let g = t.gain[i];
        assert!(g != 0.0 && g.abs() < 5e-3, "gain {g}");
        let r = characterise::sensor(&with, &t, i, &p, 9).unwrap();
        let r0 = characterise::sensor(&without, &t0, i, &p, 9).unwrap();
        let slope = |r: &characterise::SensorResult| {
            let p0 = r.start_m;
            (r.fit.eval(p0 + p.stroke) - r.fit.eval(p0)) / p.stroke
        };
        // The wire's stretch is the same in both: their difference is the gain alone.
        let seen = slope(&r) - slope(&r0);
        assert!(
            (seen + g).abs() < 0.03 * g.abs(),
            "sensor {i}: {seen:e} vs −{g:e}"
        );
    }
}

/// `(1 + k)(d − L0) + dl`: the analytic Jacobian's gain columns and the
/// geometric ones they scale, against central differences.
#[test]
fn the_gain_jacobian_matches_central_differences() {
    let m = model("isotropic", None).with_sensor_gain();
    let n = m.n_params();
    assert_eq!(m.names()[n - 1], "gain6");
    assert_eq!(m.layout().kind(n - 6), ParamKind::Gain);
    assert_eq!(m.layout().kind(n - 7), ParamKind::ZeroOffset);
    let mut x = m.nominal_params();
    let t = Truth::draw(&model("isotropic", None), &Perturbation::DEFAULT, 2);
    x.rows_mut(0, n - 6).copy_from(&t.params);
    for (k, g) in [3e-4, -2e-4, 5e-4, 1e-4, -4e-4, 2e-4].iter().enumerate() {
        x[n - 6 + k] = *g;
    }
    for q in poses::uniform(&m.rig().workspace, 5, 7) {
        let (r, jac) = kinematics::reading_jacobian(&m, &x, &q);
        assert_eq!(r, kinematics::readings(&m, &x, &q));
        let mut worst: f64 = 0.0;
        for c in 0..n {
            let h = 1e-6;
            let mut xp = x.clone();
            xp[c] += h;
            let mut xm = x.clone();
            xm[c] -= h;
            let fd = DVector::from_vec(kinematics::readings(&m, &xp, &q))
                - DVector::from_vec(kinematics::readings(&m, &xm, &q));
            for i in 0..m.n_sensors() {
                worst = worst.max((fd[i] / (2.0 * h) - jac[(i, c)]).abs());
            }
        }
        assert!(worst < 1e-8, "worst column error {worst:e}");
        // The joint Jacobian carries the scale too.
        let jq = kinematics::reading_joint_jacobian(&m, &x, &q);
        for j in 0..6 {
            let mut qp = q;
            qp[j] += 1e-6;
            let mut qm = q;
            qm[j] -= 1e-6;
            let rp = kinematics::readings(&m, &x, &qp);
            let rm = kinematics::readings(&m, &x, &qm);
            for i in 0..m.n_sensors() {
                assert!(((rp[i] - rm[i]) / 2e-6 - jq[(i, j)]).abs() < 1e-8);
            }
        }
    }
}

/// With `gain1 …` in the model the rank grows by one less than the number
/// of sensors: scaling every length (robot, nozzles, wire ends) by `1 + s`
/// while every gain moves by `−s` changes no reading, so wire lengths alone
/// cannot tell the absolute scale. The subset holds one gain at nominal (the
/// scale's gauge), and Newton–Raphson recovers the others relative to it,
/// `(1 + g_i)/(1 + g_held) − 1`, within three of their σ. Readings: the
/// model's own at the truth plus 0.1 mm of Gaussian noise. That holds where
/// the wires end at their gripper points; eyelets at known offsets are a
/// known length, which fixes the scale (through their 3 mm levers): on the
/// shipped isotropic rig all six gains join the subset.
#[test]
fn sensor_gains_are_identifiable_up_to_one_scale_and_recovered_within_their_sigma() {
    use wirecal::identify::{self, Settings};
    let eyelets = model("isotropic", None);
    let set = poses::uniform(&eyelets.rig().workspace, 102, 1);
    let with_gains = eyelets.clone().with_sensor_gain();
    let rank = |m: &wirecal::model::Model| {
        crate::fixtures::analyse(m, &set, identify::DEFAULT_PRIORITY).rank
    };
    assert_eq!(rank(&with_gains), rank(&eyelets) + eyelets.n_sensors());
    let plain = model("isotropic-shared", None);
    let m = plain.clone().with_sensor_gain();
    let n = m.n_params();
    let ns = m.n_sensors();
    let set = poses::uniform(&m.rig().workspace, 102, 1);
    let analysis =
        |m: &wirecal::model::Model| crate::fixtures::analyse(m, &set, identify::DEFAULT_PRIORITY);
    let (a0, a1) = (analysis(&plain), analysis(&m));
    assert_eq!(
        a1.rank,
        a0.rank + ns - 1,
        "rank {} without gains, {} with",
        a0.rank,
        a1.rank
    );
    let gain_cols: Vec<usize> = (n - ns..n).collect();
    let held: Vec<usize> = gain_cols
        .iter()
        .copied()
        .filter(|c| !a1.selected.contains(c))
        .collect();
    assert_eq!(held.len(), 1, "one gain is the scale's gauge: {held:?}");
    // The thirteenth null direction is the scale: every gain with the same weight.
    let scale = a1
        .null_space
        .iter()
        .find(|c| c.terms.iter().any(|(p, _)| p.starts_with("gain")))
        .expect("a null direction holds the gains");
    for g in 1..=ns {
        let w = scale
            .terms
            .iter()
            .find(|(p, _)| *p == format!("gain{g}"))
            .map(|t| t.1);
        assert!(
            w.is_some_and(|w| (w - 1.0).abs() < 1e-9),
            "gain{g}: {w:?} in {scale:?}"
        );
    }
    let t = Truth::draw(&plain, &Perturbation::DEFAULT, 8);
    let mut x = m.nominal_params();
    x.rows_mut(0, n - ns).copy_from(&t.params);
    let gains = [4e-4, -5e-4, 3e-4, -2e-4, 6e-4, -3e-4];
    for (k, g) in gains.iter().enumerate() {
        x[n - ns + k] = *g;
    }
    let clean = crate::fixtures::simulate(&m, &x, &set);
    let readings = crate::fixtures::noisy(&clean, 1e-4, 3);
    let id = identify::identify(&m, &set, &readings, &Settings::default()).unwrap();
    let est = &id.estimate;
    let gh = gains[held[0] - (n - ns)];
    let mut worst_corr: f64 = 0.0;
    for (k, g) in gains.iter().enumerate() {
        let c = n - ns + k;
        let Some(at) = est.subset.iter().position(|&s| s == c) else {
            assert_eq!(est.params[c], 0.0, "the held gain stays at nominal");
            continue;
        };
        let relative = (1.0 + g) / (1.0 + gh) - 1.0;
        let sigma = est.std_dev[at];
        let e = est.params[c];
        eprintln!(
            "gain{}: true {g:+.2e}, relative {relative:+.3e}, estimate {e:+.3e}, σ {sigma:.2e}",
            k + 1
        );
        assert!(
            (e - relative).abs() < 3.0 * sigma,
            "gain{}: {e:e} vs {relative:e} (σ {sigma:e})",
            k + 1
        );
        let dl = m.index_of(&format!("dl{}", k + 1)).unwrap();
        if let Some(b) = est.subset.iter().position(|&s| s == dl) {
            worst_corr = worst_corr.max(est.correlation[(at, b)].abs());
        }
    }
    eprintln!(
        "rank {} → {}; held {}; largest |corr(gain_i, dl_i)| {worst_corr:.3}",
        a0.rank,
        a1.rank,
        m.names()[held[0]]
    );
    assert!(worst_corr < 0.99, "{worst_corr}");
}

/// A run that estimates the sensor gains writes them out: `parameters.csv`
/// has a row per gain (all but the scale's gauge identified), and the
/// calibrated rig says where they went, since its format has no scale. With
/// the joint compliances too (after the gains), a row per joint in its unit,
/// the same figures in `report.json` with their stiffness, and a section in
/// `report.md`.
#[test]
fn a_run_with_sensor_gains_exports_them() {
    let out = crate::fixtures::scratch("sensor-gain-run");
    let (ok, err) = crate::fixtures::small_run(
        &out,
        &[
            // Shared points: one gain is the scale's gauge (eyelets fix it).
            "rig.asset=isotropic-shared",
            "rig.hardware.gain_sigma=3e-4",
            "identification.sensor_gain=true",
            "identification.joint_compliance=true",
            "identification.algorithms=[\"nr\"]",
            // A stated σ of 0 holds nothing as weak: every gain and
            // compliance the rig can see is estimated and exported.
            "identification.noise_mm=0",
            // 62 parameters: 10 poses' 60 readings would fit them exactly.
            "poses.count=20",
            "identification.splits=[18]",
        ],
    );
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(out.join("parameters.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let tail: Vec<&str> = lines[lines.len() - 6..]
        .iter()
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(tail, ["c1", "c2", "c3", "c4", "c5", "c6"], "{csv}");
    for l in &lines[lines.len() - 6..] {
        assert!(l.contains(",rad/(N·m),identified,"), "{l}");
    }
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("gain2,") && l.contains(",1,")),
        "{csv}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let run = &json["splits"][0]["runs"][0];
    let joints = run["joint_compliance"].as_array().unwrap();
    assert_eq!(joints.len(), 6, "{run}");
    for (j, c) in joints.iter().enumerate() {
        assert_eq!(c["joint"], j + 1);
        let row = run["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == format!("c{}", j + 1))
            .unwrap();
        assert_eq!(c["compliance"], row["estimate"]);
        assert_eq!(c["compliance_sigma"], row["sigma"]);
        if let Some(k) = c["stiffness"].as_f64() {
            assert!((k * c["compliance"].as_f64().unwrap() - 1.0).abs() < 1e-12);
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Joint compliance (identified, ±1σ)"), "{md}");
    let gains: Vec<&str> = csv.lines().filter(|l| l.starts_with("gain")).collect();
    assert_eq!(gains.len(), 6, "{csv}");
    let identified = gains.iter().filter(|l| l.contains(",identified,")).count();
    assert_eq!(identified, 5, "{gains:?}");
    let rig = std::fs::read_to_string(out.join("calibrated-rig.toml")).unwrap();
    assert!(
        rig.contains("sensor gains (gain1 …) are in parameters.csv"),
        "{rig}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
