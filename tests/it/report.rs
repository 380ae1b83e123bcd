//! The calibration job and its report.

use crate::fixtures::{drawn, model, noisy, scratch};
use wirecal::identify::Estimator;
use wirecal::identify::calibrate::{self, CalibrationSpec};
use wirecal::report::Report;
use wirecal::truth::Perturbation;

#[test]
fn splits_and_methods_are_reported_like_tables_7_and_8() {
    let model = model("isotropic", None);
    let (x_true, set, clean) = drawn(&model, 3, 102, 2);
    let readings = noisy(&clean, 1e-4, 4);
    let spec = CalibrationSpec {
        splits: vec![50, 80, 102],
        estimators: vec![Estimator::NewtonRaphson, Estimator::IteratedEkf],
        prior_sigma: Some(Perturbation::DEFAULT.sigmas(&model)),
        noise_sigma: Some(1e-4),
        ..CalibrationSpec::default()
    };
    let splits = calibrate::calibrate(&model, &set, &readings, &spec, Some(&x_true)).unwrap();
    assert_eq!(splits.len(), 3);
    assert_eq!(
        (splits[0].calibration_poses, splits[0].control_poses),
        (50, 52)
    );
    assert!(splits[2].before_control.is_none() && splits[2].runs[0].control.is_none());
    for sp in &splits {
        for r in &sp.runs {
            // After calibration the readings fit to the noise; pose errors shrink far below before.
            assert!(r.calibration.rms < 1.2e-4, "{:?}", r.calibration);
            let t = r.truth.unwrap();
            println!(
                "{} {:?}: E_Spos best fit {:.3e} m (rig frame {:.3e} m), E_Srot {:.3e} rad",
                sp.calibration_poses,
                r.method,
                t.after_aligned.position_rms,
                t.after_rig_frame.position_rms,
                t.after_aligned.rotation_rms
            );
            // Measured after/before: 0.0071 to 0.0111 over the splits and methods.
            assert!(
                t.after_aligned.position_rms < 0.03 * t.before_aligned.position_rms,
                "{t:?}"
            );
        }
    }
    let report = Report::new(&model, "simulation", set.len(), splits).unwrap();
    let json: serde_json::Value = serde_json::from_str(&report.json().unwrap()).unwrap();
    assert_eq!(json["schema"], "wirecal.report/1");
    assert_eq!(json["splits"][1]["runs"][1]["method"], "ekf");
    let md = report.markdown();
    assert!(
        md.contains("| 50/52 | N-R |") && md.contains("| 102/- | EKF |"),
        "{md}"
    );
    let dir = scratch("report");
    report.write(&dir).unwrap();
    assert!(dir.join("report.json").exists() && dir.join("report.md").exists());
    std::fs::remove_dir_all(&dir).unwrap();
    // A split larger than the data is an error that says so.
    let bad = CalibrationSpec {
        splits: vec![200],
        ..spec
    };
    let e = calibrate::calibrate(&model, &set, &readings, &bad, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected a calibration set of 1..=102"), "{e}");
    // The default spec: one split of every pose, Newton–Raphson.
    let splits =
        calibrate::calibrate(&model, &set, &readings, &CalibrationSpec::default(), None).unwrap();
    assert_eq!(splits.len(), 1);
    assert_eq!(
        (splits[0].calibration_poses, splits[0].control_poses),
        (102, 0)
    );
    assert_eq!(splits[0].runs[0].method, Estimator::NewtonRaphson);
    assert!(splits[0].runs[0].calibration.rms < 1.2e-4);
}
