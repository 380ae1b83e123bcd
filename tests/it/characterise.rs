//! The characterisation bench (paper §III.B) and the compensation it yields:
//! the slide finds each sensor's degree, its curve matches the reel's own
//! error, hysteresis is recovered, and the compensation's algebra undoes the
//! drum's error on zeroed rig readings.

use crate::fixtures::{model_with, scratch, wirecal};
use nalgebra::Vector3;
use std::path::Path;
use wirecal::bench::characterise::{self, Protocol};
use wirecal::bench::{Reel, Wire};
use wirecal::model::Model;
use wirecal::model::SensorHardware;
use wirecal::sensor::compensation::{self, Compensation};
use wirecal::truth::{Perturbation, Truth};

/// 0.3 % FS drum non-linearity (datasheets: 0.01–0.35 %), the rest at defaults (0.1 mm noise).
fn realistic() -> SensorHardware {
    SensorHardware {
        nonlinearity: 3e-3,
        ..SensorHardware::default()
    }
}

/// Sensor `i`'s reel on the slide, its wire along x from the origin, unquantised.
fn slide_reel(hw: &SensorHardware, m: &Model, i: usize, truth: &Truth) -> Reel {
    let mut reel = Reel::new(
        hw,
        &m.rig().sensors[i],
        i,
        Vector3::zeros(),
        Vector3::x(),
        truth,
        false,
    );
    reel.quantise = false;
    reel
}

/// The straight wire of a payout `p` along the slide, as the reel sees it.
fn straight(reel: &Reel, p: f64) -> Wire {
    reel.wire(&Vector3::new(p, 0.0, 0.0))
}

#[test]
fn the_bench_finds_the_cubic_sensor_and_the_quadratic_ones_by_itself() {
    let m = model_with("isotropic", realistic());
    let mut wrong = Vec::new();
    for seed in 1..=3 {
        let truth = Truth::draw(&m, &Perturbation::DEFAULT, seed);
        let results = characterise::all(&m, &truth, &Protocol::default(), seed, None).unwrap();
        assert_eq!(results.len(), 6);
        for (i, r) in results.iter().enumerate() {
            assert_eq!(r.points.len(), 14 * 4);
            let want = if i == 0 { 3 } else { 2 };
            if r.degree != want {
                wrong.push(format!("seed {seed} {}: degree {}", r.sensor, r.degree));
            }
            // What is left is the 0.1 mm repeatability (and the quantisation).
            assert!(
                (6e-5..1.4e-4).contains(&r.residual_rms_m),
                "{}: {}",
                r.sensor,
                r.residual_rms_m
            );
        }
    }
    // The cubic must always be found; a 1 % test may keep a spurious cubic
    // term on one of the fifteen quadratic sensors.
    assert!(
        wrong.len() <= 1 && !wrong.iter().any(|w| w.contains("S1:")),
        "{wrong:?}"
    );
}

#[test]
fn the_fitted_curve_is_the_reels_own_error() {
    // Noise and hysteresis off: what the slide measures is the drum's
    // non-linearity and the wire's stretch, computed here from the reel directly.
    // A fine encoder (0.6 µm a count) keeps quantisation out of the comparison.
    let hw = SensorHardware {
        repeatability: 0.0,
        hysteresis: 0.0,
        counts_per_rev: 4096 * 64,
        ..realistic()
    };
    let m = model_with("isotropic", hw);
    let truth = Truth::draw(&m, &Perturbation::DEFAULT, 4);
    for i in [0, 3] {
        let r = characterise::sensor(&m, &truth, i, &Protocol::default(), 9).unwrap();
        let reel = slide_reel(&hw, &m, i, &truth);
        let p0 = r.start_m;
        let d0 = reel.drum_length(&straight(&reel, p0), 0.0);
        let mut worst: f64 = 0.0;
        let mut largest: f64 = 0.0;
        for k in 0..=65 {
            let p = p0 + 0.01 * f64::from(k);
            let e_true = (p - p0) - (reel.drum_length(&straight(&reel, p), 0.0) - d0);
            worst = worst.max((r.fit.eval(p) - e_true).abs());
            largest = largest.max(e_true.abs());
        }
        // The sensor's 38 µm counts and the reference's 1 µm ones are all that separate them.
        assert!(largest > 1e-3, "sensor {i}: the error is only {largest} m");
        assert!(
            worst < 1.5e-5,
            "sensor {i}: fit off the reel's error by {worst} m"
        );
    }
}

#[test]
fn the_bench_recovers_the_hysteresis() {
    let hw = SensorHardware {
        repeatability: 1e-5,
        hysteresis: 2e-4,
        ..realistic()
    };
    let m = model_with("isotropic", hw);
    let truth = Truth::draw(&m, &Perturbation::DEFAULT, 2);
    let r = characterise::sensor(&m, &truth, 1, &Protocol::default(), 5).unwrap();
    // Up passes read h/2 short, down passes h/2 long: up − down = +h.
    assert!(
        (r.hysteresis_mean_m - 2e-4).abs() < 1.5e-5,
        "{}",
        r.hysteresis_mean_m
    );
    // Without the play the same test measures noise only.
    let m0 = model_with(
        "isotropic",
        SensorHardware {
            hysteresis: 0.0,
            ..hw
        },
    );
    let r0 = characterise::sensor(&m0, &truth, 1, &Protocol::default(), 5).unwrap();
    assert!(
        r0.hysteresis_mean_m.abs() < 1.5e-5,
        "{}",
        r0.hysteresis_mean_m
    );
}

#[test]
fn compensation_undoes_the_drum_error_on_zeroed_rig_readings() {
    // Rig readings of sensor i zeroed at its nominal home payout l0:
    // r = D(p) − D(l0). Corrected, they must be the payout change p − l0.
    let hw = SensorHardware {
        repeatability: 0.0,
        hysteresis: 0.0,
        ..realistic()
    };
    let m = model_with("isotropic", hw);
    let truth = Truth::draw(&m, &Perturbation::DEFAULT, 6);
    let results = characterise::all(&m, &truth, &Protocol::default(), 3, None).unwrap();
    let table = characterise::compensation(&results, "test");
    let n = m.n_sensors();
    let offsets: Vec<f64> = (-6..=6).map(|k| 0.05 * f64::from(k)).collect();
    let mut readings = Vec::new();
    let mut truth_change = Vec::new();
    for d in &offsets {
        for i in 0..n {
            let mut reel = slide_reel(&hw, &m, i, &truth);
            reel.zero_error = 0.0;
            let home = m.l0()[i];
            reel.zero(reel.drum_length(&straight(&reel, home), 0.0));
            let p = home + d;
            let (_, r) = reel
                .read(reel.drum_length(&straight(&reel, p), 0.0))
                .unwrap();
            readings.push(r);
            truth_change.push(*d);
        }
    }
    let raw_worst = readings
        .iter()
        .zip(&truth_change)
        .fold(0.0, |a: f64, (r, t)| a.max((r - t).abs()));
    let applied = compensation::apply(&m, &table, &mut readings).unwrap();
    assert_eq!(applied.sensors.len(), n);
    assert!(applied.warnings().is_empty(), "{:?}", applied.warnings());
    let worst = readings
        .iter()
        .zip(&truth_change)
        .fold(0.0, |a: f64, (r, t)| a.max((r - t).abs()));
    assert!(raw_worst > 1e-3, "raw readings off by only {raw_worst} m");
    assert!(
        worst < 3e-5,
        "compensated readings off by {worst} m (raw {raw_worst} m)"
    );
}

#[test]
fn tables_round_trip_and_bad_tables_are_named() {
    let m = model_with("isotropic", realistic());
    let truth = Truth::draw(&m, &Perturbation::DEFAULT, 1);
    let results = characterise::all(&m, &truth, &Protocol::default(), 1, Some("S2")).unwrap();
    assert_eq!(results.len(), 1);
    let table = characterise::compensation(&results, "one sensor");
    let text = table.to_toml().unwrap();
    let back = Compensation::parse(Path::new("c.toml"), &text).unwrap();
    assert_eq!(back, table);
    // A curve with the wrong number of coefficients.
    let bad = text.replace("degree = 2", "degree = 4");
    let e = Compensation::parse(Path::new("c.toml"), &bad).unwrap_err();
    assert!(e.to_string().contains("sensor.S2.coefficients_m"), "{e}");
    // A curve for a sensor the rig does not have.
    let other = text.replace("[sensor.S2]", "[sensor.S9]");
    let t = Compensation::parse(Path::new("c.toml"), &other).unwrap();
    let mut r = vec![0.0; m.n_sensors()];
    let e = compensation::apply(&m, &t, &mut r).unwrap_err();
    assert!(e.to_string().contains("S9"), "{e}");
    // An unknown sensor name for the bench itself.
    let e = characterise::all(&m, &truth, &Protocol::default(), 1, Some("S7")).unwrap_err();
    assert!(e.to_string().contains("S7"), "{e}");
}

#[test]
fn the_command_writes_the_reports_and_a_table_that_replay_accepts() {
    let dir = scratch("characterise");
    let (ok, _, stderr) = wirecal(&[
        "characterise",
        "--sensor",
        "S1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    for f in [
        "characterisation.json",
        "characterisation.md",
        "compensation.toml",
        "characterisation-S1.svg",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let table = Compensation::load(&dir.join("compensation.toml")).unwrap();
    assert_eq!(table.sensor.keys().collect::<Vec<_>>(), ["S1"]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("characterisation.json")).unwrap())
            .unwrap();
    assert_eq!(json["sensors"][0]["points"].as_array().unwrap().len(), 56);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_rig_bench_reads_with_the_same_play() {
    // No noise, no joint repeatability or lost motion: a pose read after coming from either side
    // differs by the play, +h for a wire that arrived shortening.
    let h = 1e-3;
    let hw = SensorHardware {
        repeatability: 0.0,
        sample_noise: 0.0,
        hysteresis: h,
        ..SensorHardware::default()
    };
    let m = model_with("isotropic", hw);
    let truth = Truth::draw(&m, &Perturbation::DEFAULT, 1);
    let physics = wirecal::bench::PhysicsConfig {
        joint_repeatability: vec![0.0; 6],
        lost_motion: vec![0.0; 6],
        ..Default::default()
    };
    let mut bench = wirecal::bench::Bench::new(&m, &truth, &physics, 1).unwrap();
    let q0 = [0.1, 0.05, -0.05, 0.1, 0.1, 0.1];
    let qa: [f64; 6] = std::array::from_fn(|j| q0[j] + 0.06);
    let qb: [f64; 6] = std::array::from_fn(|j| q0[j] - 0.06);
    let a = bench.visit(&qa.into()).unwrap();
    let from_a = bench.visit(&q0.into()).unwrap();
    let b = bench.visit(&qb.into()).unwrap();
    let from_b = bench.visit(&q0.into()).unwrap();
    let res = hw.resolution();
    let mut seen = 0;
    for i in 0..m.n_sensors() {
        let (la, lb) = (a.truth.wires[i].length, b.truth.wires[i].length);
        let l0 = from_a.truth.wires[i].length;
        let diff = from_a.readings().unwrap()[i] - from_b.readings().unwrap()[i];
        if la > l0 + h && lb < l0 - h {
            assert!((diff - h).abs() <= 2.0 * res, "S{}: {diff}", i + 1);
            seen += 1;
        } else if la < l0 - h && lb > l0 + h {
            assert!((diff + h).abs() <= 2.0 * res, "S{}: {diff}", i + 1);
            seen += 1;
        }
    }
    assert!(seen >= 3, "only {seen} wires changed direction");
}
