//! Hostile input: every case a hostile but realistic user found
//! that panicked, aborted or silently computed garbage now gets an error
//! naming the file, the place and what was expected.

use crate::fixtures::{csv_of, drawn, model, scratch, small_run, wirecal};
use wirecal::bench::PhysicsConfig;
use wirecal::design::plan::{self, Objective};
use wirecal::identify::RTOL;
use wirecal::identify::calibrate::{self, CalibrationSpec};
use wirecal::log::import;
use wirecal::model::poses;

#[test]
fn identifiability_flags_out_of_range_are_refused_by_the_parser() {
    for bad in ["nan", "inf", "1", "0", "-1"] {
        let (ok, _, err) = wirecal(&["identifiability", &format!("--rtol={bad}")]);
        assert!(!ok, "--rtol {bad}");
        assert!(err.contains("expected a number in (0, 1)"), "{bad}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let (ok, _, err) = wirecal(&["identifiability", "--poses", "100000000000"]);
    assert!(!ok);
    assert!(err.contains("1..=100000"), "{err}");
    let (ok, _, err) = wirecal(&["plan-poses", "--candidates", "9999999999"]);
    assert!(!ok);
    assert!(err.contains("1..=200000"), "{err}");
}

#[test]
fn the_library_refuses_a_tolerance_outside_the_unit_interval() {
    let m = model("isotropic", None);
    let set = poses::uniform(&m.rig().workspace, 30, 1);
    for rtol in [f64::NAN, f64::INFINITY, 1.0, 0.0, -1.0] {
        let r =
            wirecal::identify::analyse(&m, &m.nominal_params(), &set, &Default::default(), rtol);
        assert!(r.is_err(), "{rtol}");
    }
}

#[test]
fn a_tiny_tolerance_does_not_count_rounding_noise_in_the_rank() {
    // rtol = 1e-30 once counted σ ≈ 1e-16·σ1 (rank 56 of the 51 the default finds).
    let m = model("isotropic-shared", None);
    let set = poses::uniform(&m.rig().workspace, 102, 1);
    let x = m.nominal_params();
    let p = Default::default();
    let default = wirecal::identify::analyse(&m, &x, &set, &p, RTOL).unwrap();
    let tiny = wirecal::identify::analyse(&m, &x, &set, &p, 1e-30).unwrap();
    assert_eq!(tiny.rank, default.rank);
    assert_eq!(default.rank, 51);
}

#[test]
fn plan_poses_with_no_more_candidates_than_poses_is_an_error_not_a_panic() {
    let m = model("isotropic", None);
    let opts = plan::GridOptions {
        n: 1,
        candidates: 1,
        objective: Objective::O1,
        full_range: false,
        seed: 1,
        random_grids: 1,
        priority: Default::default(),
        rtol: RTOL,
    };
    let Err(e) = plan::plan(&m, &PhysicsConfig::default(), &opts) else {
        panic!("a plan from one candidate");
    };
    let e = e.to_string();
    assert!(
        e.starts_with("candidates 1: ") && e.contains("draw more candidates"),
        "{e}"
    );
}

#[test]
fn a_calibration_set_with_no_more_readings_than_parameters_is_an_error() {
    let m = model("isotropic", None);
    let (x, set, readings) = drawn(&m, 3, 12, 3);
    let spec = CalibrationSpec {
        splits: vec![1],
        ..CalibrationSpec::default()
    };
    let e = calibrate::calibrate(&m, &set, &readings, &spec, Some(&x))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no more than the 6 identified parameters"),
        "{e}"
    );
    // Enough poses still calibrate.
    let spec = CalibrationSpec {
        splits: vec![12],
        ..CalibrationSpec::default()
    };
    assert!(calibrate::calibrate(&m, &set, &readings, &spec, Some(&x)).is_ok());
}

#[test]
fn an_imported_angle_or_count_out_of_range_names_its_line_and_column() {
    let dir = scratch("hostile-import");
    let m = model("isotropic", None);
    let (x, set, _) = drawn(&m, 5, 3, 5);
    let res = 2e-5;
    let good = csv_of(&m, &x, &set, res);
    let log = dir.join("log.mcap");
    let run = |text: &str| {
        let csv = dir.join("data.csv");
        std::fs::write(&csv, text).unwrap();
        import::import_command(&csv, "doghi", "isotropic", None, res, &log)
    };
    run(&good).unwrap();
    // Line 3 is the first data row (a comment and the header come first).
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[2].split(',').map(String::from).collect();
    fields[2] = (fields[2].parse::<f64>().unwrap() + 400.0).to_string();
    lines[2] = fields.join(",");
    let e = run(&lines.join("\n")).unwrap_err().to_string();
    assert!(e.contains("data.csv: line 3, column 3 (q2)"), "{e}");
    assert!(e.contains("outside robot `"), "{e}");
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[4].split(',').map(String::from).collect();
    fields[10] = "9000000000000000000".into();
    lines[4] = fields.join(",");
    let e = run(&lines.join("\n")).unwrap_err().to_string();
    assert!(e.contains("data.csv: line 5, column 11 (c4)"), "{e}");
    assert!(e.contains("outside its range"), "{e}");
}

#[test]
fn an_absurd_pose_count_is_refused_before_anything_is_written() {
    let dir = scratch("hostile-count");
    let out = dir.join("run");
    let (ok, _, err) = wirecal(&[
        "run",
        "--set",
        "poses.count=1000000000000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        err.contains("poses.count") && err.contains("1..=100000"),
        "{err}"
    );
    assert!(!out.exists());
}

/// The names in `dir`, sorted.
fn names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_second_run_into_the_same_out_replaces_the_first_whole() {
    let dir = scratch("hostile-rerun");
    let out = dir.join("o");
    let (ok, err) = small_run(&out, &[]);
    assert!(ok, "{err}");
    assert!(out.join("log.mcap").is_file());
    let (ok, err) = small_run(&out, &["outputs.mcap=false", "outputs.plots=false"]);
    assert!(ok, "{err}");
    let left = names(&out);
    assert!(!left.contains(&"log.mcap".to_string()), "{left:?}");
    // No plot of the first run survives; the rig picture is always written.
    let svgs: Vec<&String> = left.iter().filter(|n| n.ends_with(".svg")).collect();
    assert_eq!(svgs, vec!["rig.svg"], "{left:?}");
    // Nothing but the output is left beside it.
    assert_eq!(names(&dir), vec!["o".to_string()]);
}

#[test]
fn a_run_that_fails_late_leaves_the_earlier_output_untouched() {
    let dir = scratch("hostile-late");
    let out = dir.join("o");
    let (ok, err) = small_run(&out, &[]);
    assert!(ok, "{err}");
    let before = std::fs::read(out.join("report.json")).unwrap();
    // Fails after the simulation: one calibration pose cannot identify anything useful.
    let (ok, err) = small_run(&out, &["identification.splits=[1]", "seed=2"]);
    assert!(!ok);
    assert!(err.contains("no more than the"), "{err}");
    assert_eq!(std::fs::read(out.join("report.json")).unwrap(), before);
    assert_eq!(names(&dir), vec!["o".to_string()]);
}

#[test]
fn out_at_a_file_or_at_a_foreign_folder_is_refused() {
    let dir = scratch("hostile-out");
    let file = dir.join("f");
    std::fs::write(&file, "x").unwrap();
    let (ok, err) = small_run(&file, &[]);
    assert!(!ok);
    assert!(err.contains("expected a folder"), "{err}");
    let mine = dir.join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep").unwrap();
    let (ok, err) = small_run(&mine, &[]);
    assert!(!ok);
    assert!(err.contains("not a wirecal output"), "{err}");
    assert_eq!(names(&mine), vec!["notes.txt".to_string()]);
}

#[test]
fn a_missing_compensation_or_an_unknown_priority_parameter_fails_before_the_simulation() {
    let dir = scratch("hostile-preflight");
    let out = dir.join("o");
    let t0 = std::time::Instant::now();
    let (ok, err) = small_run(&out, &["rig.compensation=\"nope.toml\""]);
    assert!(!ok);
    assert!(
        err.contains("rig.compensation") && err.contains("nope.toml"),
        "{err}"
    );
    // B6 exists only on a rig with six ground points.
    let (ok, err) = small_run(
        &out,
        &["rig.sensors=3", "identification.priority=\"robot, B6.x\""],
    );
    assert!(!ok);
    assert!(
        err.contains("identification.priority") && err.contains("B6.x"),
        "{err}"
    );
    // The simulation of 12 poses alone takes seconds in a debug build.
    assert!(t0.elapsed().as_secs_f64() < 2.0, "{:?}", t0.elapsed());
    assert!(!out.exists());
}

#[test]
fn a_seed_beyond_toml_integers_is_refused_by_the_parser() {
    let (ok, _, err) = wirecal(&[
        "run",
        "--seed",
        "18446744073709551615",
        "--out",
        "/nonexistent/x",
    ]);
    assert!(!ok);
    assert!(
        err.contains("--seed") && err.contains("9223372036854775807"),
        "{err}"
    );
}

#[test]
fn an_imported_time_beyond_the_log_range_names_its_line() {
    let f = std::path::Path::new("data.csv");
    let text = "t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1\n1e300,0,0,0,0,0,0,1\n";
    let e = import::parse_csv(f, text, &crate::fixtures::robot(), 1)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("data.csv: line 2, column 1 (t_s)"), "{e}");
    assert!(e.contains("1e300") && e.len() < 200, "{e}");
}

#[test]
fn an_expectation_the_results_cannot_answer_is_missed_and_the_run_stands() {
    let dir = scratch("unevaluable");
    let out = dir.join("out");
    // Every pose calibrates: there is no control set to hold E_T against.
    let expect = "expect=[{index=\"E_T\", stage=\"after\", set=\"control\", max=1.0}]";
    let (ok, err) = small_run(&out, &["identification.splits=[12]", expect]);
    assert!(ok, "without --check the run succeeds: {err}");
    assert!(out.join("report.json").exists());
    // The verdict (printed on stdout) is kept with the run.
    let said = std::fs::read_to_string(out.join("expectations.txt")).unwrap();
    assert!(
        said.starts_with("MISSED  E_T after (control set) cannot be evaluated")
            && said.contains("no control set"),
        "{said}"
    );
    let (ok, out_text, err) = wirecal(&[
        "run",
        "--set",
        "poses.count=12",
        "--set",
        "identification.splits=[12]",
        "--set",
        expect,
        "--check",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("1 of 1 expectations missed"),
        "{out_text}{err}"
    );
    assert!(out_text.contains("no control set"), "{out_text}");
    assert!(
        out.join("report.json").exists(),
        "a missed check keeps the run"
    );
}

#[test]
fn an_absurd_truth_is_refused_where_it_is_written_not_blamed_on_the_settle_budget() {
    let e = wirecal::study::scenario::load(None, &["truth.translation_mm=1e9".into()], None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("truth.translation_mm (line ") && e.contains("at most 100"),
        "{e}"
    );
    assert!(!e.contains("max_settle_steps"), "{e}");
}
