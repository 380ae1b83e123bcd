//! Real measurements, first class: a real robot's data from its own files to
//! a held-out figure. The real set (a FANUC R-2000iC's laser-tracker poses,
//! docs/real-data.md) has no licence to copy, so these tests make one of the
//! same shape on the bench: single-joint sweeps, three SMRs, millimetres and
//! degrees in a headerless space-separated file, FANUC's J2/J3 coupling, a
//! reflector the bench could not sight, and one gross outlier planted in
//! the file. Each test is named after the item of the list it checks.

use crate::fixtures::{import_code, scratch, wirecal};
use serde_json::Value;
use std::path::{Path, PathBuf};
use wirecal::model::poses::Pose;

/// The tracker rig of the synthetic set: the shipped one's tracker, its
/// second reflector tilted 20° so that a turned wrist loses it first.
const RIG: &str = r#"
name = "fanuc-shaped-tracker"
description = "The shipped tracker rig, reflector R2 tilted: a turned wrist loses it first."
home_deg = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[workspace]
min_deg = [-25.0, -15.0, -30.0, -40.0, -35.0, -60.0]
max_deg = [25.0, 25.0, 15.0, 40.0, 35.0, 60.0]
[tracker]
xyz = [2.8, 0.0, 0.9]
rpy_deg = [0.0, 0.0, 180.0]
[[reflector]]
name = "R1"
xyz = [0.0, 0.06, 0.03]
[[reflector]]
name = "R2"
xyz = [-0.051962, -0.03, 0.03]
normal = [-0.342, 0.0, 0.94]
[[reflector]]
name = "R3"
xyz = [0.051962, -0.03, 0.03]
"#;

/// The bench run that makes the set (the poses visited in list order).
const SCENARIO: &str = r#"
name = "fanuc-shaped"
seed = 7
[robot]
asset = "doghi"
[rig]
asset = "rig.toml"
[poses]
file = "sweeps.toml"
route = "draw"
[identification]
splits = [36]
[physics]
# A large industrial arm's scatter: a FANUC R-2000iC repeats to ±0.05 mm.
joint_repeatability = [2e-5, 2e-5, 2e-5, 4e-5, 4e-5, 4e-5]
lost_motion = [3e-5, 3e-5, 3e-5, 6e-5, 6e-5, 6e-5]
[outputs]
rrd = false
plots = false
"#;

/// The columns of the FANUC file: three SMRs in mm, six zero columns, the
/// controller's six joint angles in degrees.
const COLUMNS: &str = "R1.x_mm,R1.y_mm,R1.z_mm,R2.x_mm,R2.y_mm,R2.z_mm,R3.x_mm,R3.y_mm,R3.z_mm,-,-,-,-,-,-,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg";

/// FANUC's J3 is the forearm's angle from the horizontal: the model's q3 is J2 + J3.
const JOINT_MAP: &str = r#"robot.joint_map=["j1", "j2", "j2 + j3", "j4", "j5", "j6"]"#;

/// Single-joint sweeps about a middle pose, six poses per joint (the model's
/// joints, degrees); the second block moves J2 with the forearm held level,
/// as the real set's coupled sweep does.
fn sweeps() -> Vec<[f64; 6]> {
    let mid = [0.0, 5.0, -5.0, 0.0, 0.0, 0.0];
    let mut out = Vec::new();
    let sweep = |j: usize, vals: [f64; 6], out: &mut Vec<[f64; 6]>| {
        for v in vals {
            let mut q = mid;
            q[j] = v;
            out.push(q);
        }
    };
    sweep(0, [-20.0, -12.0, -4.0, 4.0, 12.0, 20.0], &mut out);
    for q2 in [-8.0, -4.0, 0.0, 4.0, 8.0, 12.0] {
        out.push([0.0, q2, q2 - 8.0, 0.0, 0.0, 0.0]);
    }
    sweep(2, [-22.0, -16.0, -10.0, -4.0, 2.0, 8.0], &mut out);
    sweep(3, [-30.0, -18.0, -6.0, 6.0, 18.0, 30.0], &mut out);
    sweep(4, [-26.0, -16.0, -6.0, 6.0, 16.0, 26.0], &mut out);
    sweep(5, [-50.0, -30.0, -10.0, 10.0, 30.0, 50.0], &mut out);
    out
}

/// The synthetic set: what the bench measured, pose by pose.
struct Set {
    dir: PathBuf,
    /// Each measured pose: its index, the model's joints (rad) and x y z per
    /// reflector in the tracker frame (m; NaN where it was not seen).
    poses: Vec<(usize, Pose, Vec<f64>)>,
}

/// Runs the bench on the sweeps, into a scratch folder named `name`.
fn bench_set(name: &str) -> Set {
    let dir = scratch(name);
    std::fs::write(dir.join("rig.toml"), RIG).unwrap();
    let grid: String = sweeps()
        .iter()
        .map(|q| {
            let v: Vec<String> = q.iter().map(|a| format!("{a:?}")).collect();
            format!("[[pose]]\nq_deg = [{}]\n", v.join(", "))
        })
        .collect();
    std::fs::write(dir.join("sweeps.toml"), grid).unwrap();
    std::fs::write(dir.join("scenario.toml"), SCENARIO).unwrap();
    let loaded = wirecal::study::scenario::load(Some(&dir.join("scenario.toml")), &[], None)
        .unwrap_or_else(|e| panic!("{e}"));
    let run = wirecal::study::pipeline::run_single(&loaded, &dir.join("bench.mcap"), &mut |_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("bench.mcap"), &run.log).unwrap();
    let poses = run
        .sim
        .visits
        .iter()
        .enumerate()
        .filter_map(|(k, v)| v.readings().map(|r| (k, v.q, r.to_vec())))
        .collect();
    Set { dir, poses }
}

impl Set {
    /// The (pose, reflector) pairs the bench could not sight in measured poses.
    fn unseen(&self) -> Vec<(usize, usize)> {
        self.poses
            .iter()
            .flat_map(|(k, _, r)| {
                r.chunks(3)
                    .enumerate()
                    .filter(|(_, c)| c[0].is_nan())
                    .map(move |(b, _)| (*k, b))
            })
            .collect()
    }

    /// The set as the FANUC file lays it out: no header, spaces, mm, six
    /// zero columns, the controller's joints in degrees (J3 from the
    /// horizontal: `j3 = q3 − q2`), `nan` for a reflector not seen; `outlier`
    /// adds millimetres to one coordinate (row, coordinate, mm).
    fn fanuc_text(&self, outlier: Option<(usize, usize, f64)>) -> String {
        let mut s = String::new();
        for (row, (_, q, r)) in self.poses.iter().enumerate() {
            let mut f: Vec<String> = r
                .iter()
                .enumerate()
                .map(|(c, v)| {
                    let bump = match outlier {
                        Some((or, oc, mm)) if or == row && oc == c => mm,
                        _ => 0.0,
                    };
                    if v.is_nan() {
                        "nan".into()
                    } else {
                        format!("{:.18e}", v * 1e3 + bump)
                    }
                })
                .collect();
            f.extend(std::iter::repeat_n(format!("{:.18e}", 0.0), 6));
            let j = [q[0], q[1], q[2] - q[1], q[3], q[4], q[5]];
            f.extend(j.iter().map(|a| format!("{:.18e}", a.to_degrees())));
            s.push_str(&f.join(" "));
            s.push('\n');
        }
        s
    }

    /// Writes the FANUC-shaped file `name` and imports it with the
    /// documented command (and `more` flags): the log's path.
    fn import(&self, name: &str, text: &str, more: &[&str]) -> PathBuf {
        let file = self.dir.join(name);
        std::fs::write(&file, text).unwrap();
        let log = file.with_extension("mcap");
        let rig = self.dir.join("rig.toml");
        let mut args = vec![
            "import",
            file.to_str().unwrap(),
            "--robot",
            "doghi",
            "--rig",
            rig.to_str().unwrap(),
            "--columns",
            COLUMNS,
            "--set",
            JOINT_MAP,
            "-o",
            log.to_str().unwrap(),
        ];
        args.extend(more);
        let (ok, out, err) = wirecal(&args);
        assert!(ok, "import failed: {err}");
        assert!(out.contains("poses of tracker points"), "{out}");
        log
    }
}

/// `wirecal replay LOG --out DIR` with `more` flags: whether it succeeded,
/// stdout, stderr and report.json.
fn replay(log: &Path, out: &Path, more: &[&str]) -> (bool, String, String, Value) {
    let mut args = vec![
        "replay",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(more);
    let (ok, stdout, stderr) = wirecal(&args);
    let json = std::fs::read_to_string(out.join("report.json"))
        .map(|t| serde_json::from_str(&t).unwrap())
        .unwrap_or(Value::Null);
    (ok, stdout, stderr, json)
}

fn f(v: &Value) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("expected a number, found {v}"))
}

#[test]
fn the_synthetic_set_has_the_real_sets_shape() {
    let set = bench_set("realdata-shape");
    // Six single-joint sweeps of six poses, three SMRs each, every pose seen.
    assert_eq!(set.poses.len(), 36, "measured {}", set.poses.len());
    assert!(set.poses.iter().all(|(_, _, r)| r.len() == 9));
    // A turned wrist loses a reflector (mostly the tilted R2), never the whole pose.
    let unseen = set.unseen();
    assert!(!unseen.is_empty(), "the bench sighted every reflector");
    assert!(unseen.iter().any(|(_, b)| *b == 1), "{unseen:?}");
    assert!(
        set.poses
            .iter()
            .all(|(_, _, r)| r.iter().any(|v| v.is_finite()))
    );
    let text = set.fanuc_text(None);
    let first: Vec<&str> = text.lines().next().unwrap().split(' ').collect();
    assert_eq!(first.len(), 21);
}

#[test]
fn item1_replay_takes_a_scenario_holds_out_poses_and_runs_both_estimators() {
    let set = bench_set("realdata-item1");
    let log = set.import(
        "n.txt",
        &set.fanuc_text(None),
        &["--set", "identification.control={ every = 4 }"],
    );
    let out = set.dir.join("replay");
    let (ok, stdout, stderr, json) = replay(&log, &out, &[]);
    assert!(ok, "{stderr}");
    let split = &json["splits"][0];
    // The import recorded the hold-out: every fourth pose, 9 of 36.
    assert_eq!(split["control_poses"], 9, "{stdout}");
    assert_eq!(split["calibration_poses"], 27);
    let runs = split["runs"].as_array().unwrap();
    let methods: Vec<&str> = runs.iter().map(|r| r["method"].as_str().unwrap()).collect();
    assert_eq!(methods, ["nr", "ekf"]);
    assert!(f(&runs[0]["control"]["rms"]) > 0.0);
    assert_eq!(json["screen"]["control"].as_array().unwrap().len(), 9);
    // What was used is written beside the report, and --set overrides it.
    let used = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    assert!(used.contains("every = 4"), "{used}");
    let (ok, _, stderr, json) = replay(
        &log,
        &set.dir.join("replay2"),
        &[
            "--set",
            "identification.control=[0, 1, 2]",
            "--algorithm",
            "ekf",
        ],
    );
    assert!(ok, "{stderr}");
    assert_eq!(json["splits"][0]["control_poses"], 3);
    assert_eq!(json["splits"][0]["runs"].as_array().unwrap().len(), 1);
    // A scenario file for the replay: its splits.
    let sc = set.dir.join("settings.toml");
    std::fs::write(
        &sc,
        "name = \"mine\"\n[identification]\nsplits = [20]\ncontrol = 0.25\n",
    )
    .unwrap();
    let (ok, _, stderr, json) = replay(
        &log,
        &set.dir.join("replay3"),
        &["--scenario", sc.to_str().unwrap()],
    );
    assert!(ok, "{stderr}");
    assert_eq!(json["splits"][0]["calibration_poses"], 20);
    // 9 held out, and the 7 calibration poses the split of 20 leaves.
    assert_eq!(json["splits"][0]["control_poses"], 16);
}

#[test]
fn item2_before_measures_the_robot_not_the_guess_of_the_rig() {
    let set = bench_set("realdata-item2");
    let text = set.fanuc_text(None);
    let good = set.import("good.txt", &text, &[]);
    // The same readings with the tracker asset half a metre and 20° off:
    // a tape-measure placement.
    let off = RIG
        .replace("xyz = [2.8, 0.0, 0.9]", "xyz = [2.3, 0.3, 0.8]")
        .replace("rpy_deg = [0.0, 0.0, 180.0]", "rpy_deg = [0.0, 0.0, 160.0]");
    std::fs::write(set.dir.join("off.toml"), &off).unwrap();
    let file = set.dir.join("good.txt");
    let bad = set.dir.join("off.mcap");
    let (ok, _, err) = wirecal(&[
        "import",
        file.to_str().unwrap(),
        "--robot",
        "doghi",
        "--rig",
        set.dir.join("off.toml").to_str().unwrap(),
        "--columns",
        COLUMNS,
        "--set",
        JOINT_MAP,
        "-o",
        bad.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (ok, stdout, err, a) = replay(&good, &set.dir.join("a"), &["--algorithm", "nr"]);
    assert!(ok, "{err}");
    let (_, stdout_off, _, b) = replay(&bad, &set.dir.join("b"), &["--algorithm", "nr"]);
    let (sa, sb) = (&a["splits"][0], &b["splits"][0]);
    let (given_a, given_b) = (
        f(&sa["before_calibration"]["rms"]),
        f(&sb["before_calibration"]["rms"]),
    );
    let (fit_a, fit_b) = (
        f(&sa["before_fitted_calibration"]["rms"]),
        f(&sb["before_fitted_calibration"]["rms"]),
    );
    // The tracker is registered on its points before anything is
    // estimated, so even as given the misplaced rig's before is the robot's
    // error, not its placement's (metres); fitted (the reflectors too), both
    // are the robot's own error, to the same figure.
    assert!(
        (given_a - given_b).abs() < 1e-3 * given_a,
        "{given_a} {given_b}"
    );
    assert!((fit_a - fit_b).abs() < 1e-3 * fit_a, "{fit_a} {fit_b}");
    assert!(fit_a <= given_a + 1e-12, "{fit_a} > {given_a}");
    // Both on the terminal, labelled.
    for s in [&stdout, &stdout_off] {
        assert!(s.contains("Before, frames fitted"), "{s}");
        assert!(
            s.contains("the table's before registers the tracker on its points"),
            "{s}"
        );
    }
}

#[test]
fn item3_tracker_parameters_are_named_and_its_rig_is_exported_and_read_back() {
    use wirecal::identify::Priority;
    let model = crate::fixtures::model("tracker", None);
    let p: Priority = "tracker,reflectors,robot,T.alpha,R2.x".parse().unwrap();
    let tiers = p.tiers(&model).unwrap();
    let names =
        |t: &Vec<usize>| -> Vec<String> { t.iter().map(|&i| model.names()[i].clone()).collect() };
    assert_eq!(
        names(&tiers[0]),
        ["T.x", "T.y", "T.z", "T.alpha", "T.beta", "T.gamma"]
    );
    assert_eq!(names(&tiers[1]).len(), 9);
    assert!(names(&tiers[1]).contains(&"R2.x".to_string()));
    let e = "robot,trackers"
        .parse::<Priority>()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tracker") && e.contains("reflectors") && e.contains("T.alpha"),
        "{e}"
    );
    // A tracker replay writes calibrated-rig.toml, which loads as a rig.
    let set = bench_set("realdata-item3");
    let log = set.import(
        "n.txt",
        &set.fanuc_text(None),
        &["--set", "identification.priority=robot,tracker,reflectors"],
    );
    let out = set.dir.join("replay");
    let (ok, _, err, json) = replay(&log, &out, &[]);
    assert!(ok, "{err}");
    let rig = wirecal::model::Rig::load(out.join("calibrated-rig.toml").to_str().unwrap())
        .unwrap_or_else(|e| panic!("{e}"));
    let t = rig.tracker.as_ref().expect("a tracker rig");
    // The identified pose: the nominal one moved by the identified errors.
    let csv = std::fs::read_to_string(out.join("parameters.csv")).unwrap();
    let tx: f64 = csv
        .lines()
        .find(|l| l.starts_with("T.x,"))
        .and_then(|l| l.split(',').nth(2))
        .unwrap()
        .parse()
        .unwrap();
    // The exported rig is in the exported robot's gauge (report.json's
    // `exported.gauge.base`): undone, the tracker is where T.* put it.
    let base = &json["exported"]["gauge"]["base"];
    let v = |key: &str| -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::from_fn(|i, _| base[key][i].as_f64().unwrap())
    };
    let r = nalgebra::Rotation3::new(v("rotation_vector"));
    let p = r.inverse() * (t.pose.p - v("xyz"));
    assert!(
        (p.x - (2.8 - tx)).abs() < 1e-6 || (p.x - (2.8 + tx)).abs() < 1e-6,
        "{} {tx}",
        p.x
    );
    assert_eq!(rig.gripper.len(), 3);
    assert_eq!(json["instrument"], "tracker");
}

#[test]
fn item4_a_replay_that_does_not_converge_exits_non_zero_and_says_so() {
    let set = bench_set("realdata-item4");
    let log = set.import("n.txt", &set.fanuc_text(None), &[]);
    let out = set.dir.join("replay");
    let (ok, stdout, err, json) = replay(
        &log,
        &out,
        &[
            "--algorithm",
            "nr",
            "--set",
            "identification.max_iterations=1",
        ],
    );
    assert!(!ok, "exited 0: {stdout}");
    assert!(err.contains("did not converge"), "{err}");
    assert!(err.contains("NOT converged"), "{err}");
    // The outputs are in place, and say so too.
    assert_eq!(
        json["splits"][0]["runs"][0]["summary"]["termination"],
        "max_iterations"
    );
    let e = wirecal::Error::not_converged("x");
    assert_eq!(e.kind(), wirecal::ErrorKind::NotConverged);
}

#[test]
fn item5_one_unit_rule_for_every_csv_and_values_that_cannot_be_what_the_header_says() {
    let set = bench_set("realdata-item5");
    let rig = set.dir.join("rig.toml");
    let text = set.fanuc_text(None);
    let file = set.dir.join("n.txt");
    std::fs::write(&file, &text).unwrap();
    let import = |columns: &str| {
        wirecal(&[
            "import",
            file.to_str().unwrap(),
            "--robot",
            "doghi",
            "--rig",
            rig.to_str().unwrap(),
            "--columns",
            columns,
            "--set",
            JOINT_MAP,
            "-o",
            set.dir.join("x.mcap").to_str().unwrap(),
        ])
    };
    // Millimetres under _m: a point kilometres from a 20 m tracker.
    let (ok, _, err) = import(&COLUMNS.replace("_mm", "_m"));
    assert!(!ok);
    assert!(
        err.contains("beyond its 20 m range") && err.contains("x_mm"),
        "{err}"
    );
    // Degrees under _rad: past a full turn, or out of range read as radians.
    let (ok, _, err) = import(&COLUMNS.replace("_deg", "_rad"));
    assert!(!ok);
    assert!(err.contains("q1_deg"), "{err}");
    // A joint column without a unit is refused with the rule.
    let (ok, _, err) = import(&COLUMNS.replace("q1_deg", "q1"));
    assert!(!ok);
    assert!(err.contains("names its unit"), "{err}");
    // The long layout in mm and degrees reads as the SI one.
    let model = wirecal::model::Model::new(
        wirecal::model::Robot::load("doghi").unwrap(),
        wirecal::model::Rig::load(rig.to_str().unwrap()).unwrap(),
    );
    let si = "pose,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,reflector,x_m,y_m,z_m\n0,0.1,0.2,0.3,0,0,0,R1,-2.5,0.1,0.3\n";
    let mm = "pose,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,reflector,x_mm,y_mm,z_mm\n0,5.729577951308232,11.459155902616464,17.188733853924695,0,0,0,R1,-2500,100,300\n";
    let a = wirecal::log::points_csv::parse_csv(Path::new("si.csv"), si, &model).unwrap();
    let b = wirecal::log::points_csv::parse_csv(Path::new("mm.csv"), mm, &model).unwrap();
    for (x, y) in a.readings.iter().zip(&b.readings) {
        assert!(
            (x - y).abs() < 1e-15 || (x.is_nan() && y.is_nan()),
            "{x} {y}"
        );
    }
    for (x, y) in a.poses[0].iter().zip(&b.poses[0]) {
        assert!((x - y).abs() < 1e-15, "{x} {y}");
    }
    // correct takes _deg targets as well as bare radians.
    let t = "q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n10,0,0,0,0,0\n";
    let list = wirecal::kinematics::correct::read_targets(Path::new("t.csv"), t, 6).unwrap();
    match &list[0].1 {
        wirecal::kinematics::correct::Target::Joints(q) => {
            assert!((q[0] - 10f64.to_radians()).abs() < 1e-15)
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn item6_an_occluded_reflector_costs_the_reflector_not_the_pose() {
    let set = bench_set("realdata-item6");
    let unseen = set.unseen();
    let log = set.import("n.txt", &set.fanuc_text(None), &[]);
    let (ok, _, err, json) = replay(&log, &set.dir.join("r"), &["--algorithm", "nr"]);
    assert!(ok, "{err}");
    // Every bench pose is identified from, the partly seen ones included.
    assert_eq!(json["poses"], 36);
    assert_eq!(json["infeasible"].as_array().unwrap().len(), 0);
    // The readings' count is the sightings': 9 per pose less 3 per unseen reflector.
    let readings = f(&json["splits"][0]["runs"][0]["summary"]["readings"]) as usize;
    assert_eq!(readings, 36 * 9 - 3 * unseen.len());
    // The bench's own points.csv leaves the unseen reflector's row out.
    let csv = wirecal::log::points_csv::to_csv(
        &crate::fixtures::model("tracker", None),
        &[0],
        &[Pose::from([0.0; 6])],
        &[1.0, 2.0, 3.0, f64::NAN, f64::NAN, f64::NAN, 4.0, 5.0, 6.0],
    )
    .unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(!csv.contains("R2"), "{csv}");
}

/// The R-2000iC/165F as ROS-Industrial's `fanuc_r2000ic_support` ships it
/// (BSD licence; the macro expanded, meshes by `package://` that are not
/// here): no `<inertial>` on any link.
const R2000IC: &str = r#"<?xml version="1.0"?>
<robot name="fanuc_r2000ic165f">
  <link name="base_link"><collision><geometry><mesh filename="package://fanuc_r2000ic_support/meshes/r2000ic165f/collision/base_link.stl"/></geometry></collision></link>
  <link name="link_1"><collision><geometry><mesh filename="package://fanuc_r2000ic_support/meshes/r2000ic165f/collision/link_1.stl"/></geometry></collision></link>
  <link name="link_2"><collision><geometry><mesh filename="package://fanuc_r2000ic_support/meshes/r2000ic165f/collision/link_2.stl"/></geometry></collision></link>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
  <joint name="joint_1" type="revolute"><origin xyz="0 0 0.670" rpy="0 0 0"/><parent link="base_link"/><child link="link_1"/><axis xyz="0 0 1"/><limit lower="-3.2289" upper="3.2289" effort="0" velocity="2.26"/></joint>
  <joint name="joint_2" type="revolute"><origin xyz="0.312 0 0" rpy="0 0 0"/><parent link="link_1"/><child link="link_2"/><axis xyz="0 1 0"/><limit lower="-1.0472" upper="1.3265" effort="0" velocity="2.0"/></joint>
  <joint name="joint_3" type="revolute"><origin xyz="0 0 1.075" rpy="0 0 0"/><parent link="link_2"/><child link="link_3"/><axis xyz="0 -1 0"/><limit lower="-2.3038" upper="3.1416" effort="0" velocity="2.18"/></joint>
  <joint name="joint_4" type="revolute"><origin xyz="0 0 0.225" rpy="0 0 0"/><parent link="link_3"/><child link="link_4"/><axis xyz="-1 0 0"/><limit lower="-6.2832" upper="6.2832" effort="0" velocity="3.14"/></joint>
  <joint name="joint_5" type="revolute"><origin xyz="1.280 0 0" rpy="0 0 0"/><parent link="link_4"/><child link="link_5"/><axis xyz="0 -1 0"/><limit lower="-2.1817" upper="2.1817" effort="0" velocity="3.14"/></joint>
  <joint name="joint_6" type="revolute"><origin xyz="0.215 0 0" rpy="0 0 0"/><parent link="link_5"/><child link="link_6"/><axis xyz="-1 0 0"/><limit lower="-6.2832" upper="6.2832" effort="0" velocity="4.54"/></joint>
  <link name="flange"/>
  <joint name="joint_6-flange" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="link_6"/><child link="flange"/></joint>
</robot>
"#;

#[test]
fn item7_a_urdf_without_inertials_loads_with_one_warning_and_builds_a_bench() {
    let dir = scratch("realdata-item7");
    let path = dir.join("r2000ic165f.urdf");
    std::fs::write(&path, R2000IC).unwrap();
    let robot =
        wirecal::model::Robot::load(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
    let about: Vec<&String> = robot
        .warnings
        .iter()
        .filter(|w| w.contains("<inertial>"))
        .collect();
    assert_eq!(about.len(), 1, "{:?}", robot.warnings);
    assert!(
        about[0].contains("link_1") && about[0].contains("link_6"),
        "{}",
        about[0]
    );
    // The chain: 312 / 1075 / 1280 mm, as the real set's sweeps measure.
    let tool = robot.nominal_tool(&[0.0; 6]);
    assert!(
        (tool.p - nalgebra::Vector3::new(0.312 + 1.280 + 0.215, 0.0, 0.670 + 1.075 + 0.225)).norm()
            < 1e-12,
        "{}",
        tool.p
    );
    // Every link has a positive mass and inertia for the bench.
    for j in &robot.joints {
        assert!(j.link.mass > 0.0 && j.link.inertia.iter().all(|v| *v > 0.0));
    }
    // And import reads it: the command line takes it as the robot.
    let model = wirecal::model::Model::new(robot, wirecal::model::Rig::load("tracker").unwrap());
    assert_eq!(model.n_params(), 45);
}

#[test]
fn item8_the_joint_map_takes_fanuc_joints_to_the_model_and_back() {
    let set = bench_set("realdata-item8");
    let text = set.fanuc_text(None);
    // Without the map, the coupled sweep's J3 is read as the model's q3:
    // the import's range check or the fit says so.
    let file = set.dir.join("n.txt");
    std::fs::write(&file, &text).unwrap();
    let rig = set.dir.join("rig.toml");
    let plain = set.dir.join("plain.mcap");
    let (ok, _, err) = wirecal(&[
        "import",
        file.to_str().unwrap(),
        "--robot",
        "doghi",
        "--rig",
        rig.to_str().unwrap(),
        "--columns",
        COLUMNS,
        "-o",
        plain.to_str().unwrap(),
    ]);
    let mapped = set.import("m.txt", &text, &[]);
    let (_, _, _, with) = replay(&mapped, &set.dir.join("with"), &["--algorithm", "nr"]);
    let before_with = f(&with["splits"][0]["before_fitted_calibration"]["rms"]);
    if ok {
        let (_, _, _, without) = replay(&plain, &set.dir.join("without"), &["--algorithm", "nr"]);
        let before_without = f(&without["splits"][0]["before_fitted_calibration"]["rms"]);
        assert!(
            before_without > 10.0 * before_with,
            "{before_without} {before_with}"
        );
    } else {
        assert!(err.contains("joint map"), "{err}");
    }
    // The replay's poses are the bench's model joints.
    let replayed = wirecal::log::replay_file(&mapped, &Default::default()).unwrap();
    for ((_, q, _), p) in set.poses.iter().zip(&replayed.poses) {
        for (a, b) in q.iter().zip(p) {
            assert!((a - b).abs() < 1e-12, "{q:?} {p:?}");
        }
    }
    // The export records the map, and reads it back.
    let out = set.dir.join("with");
    let toml = std::fs::read_to_string(out.join("calibrated-robot.toml")).unwrap();
    assert!(
        toml.contains("joint_map = [\"j1\", \"j2\", \"j2 + j3\""),
        "{toml}"
    );
    let back =
        wirecal::model::Robot::load(out.join("calibrated-robot.toml").to_str().unwrap()).unwrap();
    let map = back.joint_map.expect("the map read back");
    let j = [0.1, -0.5, 0.5, 0.0, 0.2, 0.0];
    assert_eq!(map.to_model(&j)[2], 0.0);
}

#[test]
fn item9_a_gross_outlier_is_named_and_left_out_and_the_figure_comes_back() {
    let set = bench_set("realdata-item9");
    // 5 mm on one coordinate of one pose, as the real set's check planted.
    let (row, coord) = (20, 4);
    let planted = set.poses[row].0;
    let clean = set.import("clean.txt", &set.fanuc_text(None), &[]);
    let dirty = set.import("dirty.txt", &set.fanuc_text(Some((row, coord, 5.0))), &[]);
    let nr = ["--algorithm", "nr"];
    let (ok, _, err, c) = replay(&clean, &set.dir.join("c"), &nr);
    assert!(ok, "{err}");
    let clean_et = f(&c["splits"][0]["runs"][0]["calibration"]["rms"]);
    // The clean set names no pose.
    let flagged = |j: &Value| -> Vec<u64> {
        j["screen"]["poses"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["outlier"] == true)
            .map(|p| p["pose"].as_u64().unwrap())
            .collect()
    };
    assert!(flagged(&c).is_empty(), "{:?}", flagged(&c));
    // Flagged by default: named on the terminal and in the report, all poses used.
    let (ok, stdout, _, d) = replay(&dirty, &set.dir.join("d"), &nr);
    assert!(ok);
    assert_eq!(flagged(&d), [planted as u64]);
    assert!(stdout.contains(&format!("pose {planted} (")), "{stdout}");
    let dirty_et = f(&d["splits"][0]["runs"][0]["calibration"]["rms"]);
    assert!(dirty_et > 1.5 * clean_et, "{dirty_et} {clean_et}");
    // Excluded: the pose named, the figure within 5 % of the clean one
    // (over one pose fewer), and the figure with it beside.
    let (ok, stdout, err, e) = replay(
        &dirty,
        &set.dir.join("e"),
        &[
            "--algorithm",
            "nr",
            "--set",
            "identification.outliers=exclude",
        ],
    );
    assert!(ok, "{err}");
    let excluded: Vec<u64> = e["screen"]["excluded"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["pose"].as_u64().unwrap())
        .collect();
    assert_eq!(excluded, [planted as u64]);
    let after = f(&e["splits"][0]["runs"][0]["calibration"]["rms"]);
    assert!(
        (after / clean_et - 1.0).abs() < 0.05,
        "{after} against {clean_et}"
    );
    assert!((f(&e["screen"]["with_every_pose"]) - dirty_et).abs() < 1e-12);
    assert!(
        stdout.contains(&format!("Left out as an outlier: pose {planted}")),
        "{stdout}"
    );
    let md = std::fs::read_to_string(set.dir.join("e/report.md")).unwrap();
    assert!(
        md.contains("## Residuals per pose") && md.contains("outlier"),
        "{md}"
    );
    assert!(set.dir.join("e/pose-residuals.svg").is_file());
}

#[test]
fn item9_the_tracker_is_weighted_along_and_across_its_beam() {
    use wirecal::identify::{self, Estimator, Measurements, NewtonOptions, Settings};
    // A noisy tracker fit: the whitened residuals of the truth are unit σ
    // (in the model's reading σ), which an unweighted fit cannot give.
    let model = crate::fixtures::model("tracker", None);
    let x = wirecal::truth::draw(&model, &wirecal::truth::Perturbation::DEFAULT, 3);
    let poses = wirecal::model::poses::uniform(&model.rig().workspace, 80, 4);
    let clean = crate::fixtures::simulate(&model, &x, &poses);
    let hw = model.rig().tracker.as_ref().unwrap().hardware;
    use rand::SeedableRng;
    use rand_distr::Distribution;
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let unit = rand_distr::Normal::new(0.0, 1.0).unwrap();
    let noisy: Vec<f64> = clean
        .chunks(3)
        .flat_map(|c| {
            let y = nalgebra::Vector3::new(c[0], c[1], c[2]);
            let n = hw.perturb(&y, [0; 3].map(|_| unit.sample(&mut rng)));
            [n.x, n.y, n.z]
        })
        .collect();
    let data = Measurements {
        poses: &poses,
        readings: &noisy,
    };
    let id = identify::identify(
        &model,
        &poses,
        &noisy,
        &Settings {
            estimator: Estimator::NewtonRaphson,
            newton: NewtonOptions::default(),
            ..Settings::default()
        },
    )
    .unwrap();
    // N-R's σ̂ is of the whitened residuals: the model's reading σ, within 10 %.
    let ratio = id.estimate.noise_sigma / model.reading_sigma();
    assert!((ratio - 1.0).abs() < 0.1, "σ̂ / σ = {ratio}");
    let _ = data;
}

#[test]
fn item10_a_pose_marked_not_measured_is_left_out_with_its_reason_and_the_words_fit_the_tracker() {
    let set = bench_set("realdata-item10");
    // The long layout with a measured column and a reason.
    let mut csv = String::from(
        "pose,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,reflector,x_m,y_m,z_m,measured,reason\n",
    );
    for (row, (k, q, r)) in set.poses.iter().enumerate() {
        let qs: Vec<String> = q.iter().map(|v| v.to_string()).collect();
        for (b, c) in r.chunks(3).enumerate() {
            if c[0].is_nan() {
                continue;
            }
            let (m, why) = if row == 3 {
                ("0", "the robot was bumped")
            } else {
                ("1", "")
            };
            csv.push_str(&format!(
                "{k},{},R{},{},{},{},{m},{why}\n",
                qs.join(","),
                b + 1,
                c[0],
                c[1],
                c[2]
            ));
        }
    }
    let file = set.dir.join("points.csv");
    std::fs::write(&file, &csv).unwrap();
    let log = set.dir.join("p.mcap");
    let rig = set.dir.join("rig.toml");
    let (ok, out, err) = wirecal(&[
        "import",
        file.to_str().unwrap(),
        "--robot",
        "doghi",
        "--rig",
        rig.to_str().unwrap(),
        "-o",
        log.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("1 poses marked not measured"), "{out}");
    let (ok, stdout, err, json) = replay(&log, &set.dir.join("r"), &[]);
    assert!(ok, "{err}");
    assert_eq!(json["poses"], 35);
    let inf = &json["infeasible"][0];
    assert_eq!(inf["pose"], set.poses[3].0);
    assert_eq!(inf["reasons"][0], "the robot was bumped");
    // Both estimators by default, as a run; worded for a tracker.
    assert_eq!(json["splits"][0]["runs"].as_array().unwrap().len(), 2);
    assert!(stdout.contains("a laser tracker, 3 reflectors"), "{stdout}");
    assert!(!stdout.contains("sensors"), "{stdout}");
    let md = std::fs::read_to_string(set.dir.join("r/report.md")).unwrap();
    assert!(!md.contains("wire residual"), "{md}");
}

#[test]
fn item11_a_tracker_runs_log_has_no_wire_channels() {
    let set = bench_set("realdata-item11");
    let log = wirecal::log::read_log(
        &std::fs::read(set.dir.join("bench.mcap")).unwrap(),
        Path::new("bench.mcap"),
    )
    .unwrap();
    let wires: Vec<&String> = log
        .messages
        .keys()
        .filter(|t| t.starts_with("/wire"))
        .collect();
    assert!(wires.is_empty(), "{:?}", log.messages);
    assert_eq!(log.messages["/tracker/points"], 36);
    // And it replays to the run's figures.
    let (ok, _, err, json) = replay(&set.dir.join("bench.mcap"), &set.dir.join("r"), &[]);
    assert!(ok, "{err}");
    assert_eq!(json["poses"], 36);
}

/// A 6-D set: each pose's probe frame in the tracker frame (x y z in mm, a
/// unit quaternion) for a truth whose reflectors are the nominal ones moved
/// rigidly by the probe's pose on the tool `probe` (tool errors zero, so the
/// rig's reflectors carry the probe's pose alone), with noise `sigma_mm` on
/// the position and `sigma_rad` about each axis, from `seed`. The frame is
/// solved from the three true points by Gram–Schmidt (not wirecal's Kabsch).
fn six_d_csv(
    model: &wirecal::model::Model,
    probe: &wirecal::model::frame::Frame,
    poses: &[Pose],
    noise: Option<(f64, f64, u64)>,
) -> (String, nalgebra::DVector<f64>) {
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let mut x = wirecal::truth::draw(model, &wirecal::truth::Perturbation::DEFAULT, 7);
    let names = model.names().to_vec();
    for (i, n) in names.iter().enumerate() {
        if n.ends_with('7') {
            x[i] = 0.0;
        }
    }
    let v: Vec<Vector3<f64>> = model.rig().gripper.iter().map(|g| g.xyz).collect();
    for (k, vk) in v.iter().enumerate() {
        let i = model.layout().gripper(k);
        let g = probe.point(vk);
        x.rows_mut(i, 3).copy_from(&g);
    }
    let triad = |p: &[Vector3<f64>]| {
        let e1 = (p[1] - p[0]).normalize();
        let e2 = (p[2] - p[0] - e1 * e1.dot(&(p[2] - p[0]))).normalize();
        Matrix3::from_columns(&[e1, e2, e1.cross(&e2)])
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(noise.map_or(0, |n| n.2));
    let unit = Normal::new(0.0, 1.0).unwrap();
    let mut csv =
        String::from("pose,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,x_mm,y_mm,z_mm,qw,qx,qy,qz\n");
    for (k, q) in poses.iter().enumerate() {
        let y = wirecal::kinematics::readings(model, &x, q);
        let y: Vec<Vector3<f64>> = y
            .chunks(3)
            .map(|c| Vector3::new(c[0], c[1], c[2]))
            .collect();
        let mut r = triad(&y) * triad(&v).transpose();
        let mut p = y[0] - r * v[0];
        if let Some((s_mm, s_rad, _)) = noise {
            p += Vector3::from_fn(|_, _| unit.sample(&mut rng)) * s_mm * 1e-3;
            let w = Vector3::from_fn(|_, _| unit.sample(&mut rng)) * s_rad;
            r = *nalgebra::Rotation3::from_scaled_axis(w).matrix() * r;
        }
        let u = UnitQuaternion::from_matrix(&r);
        let qs: Vec<String> = q.iter().map(|a| a.to_string()).collect();
        csv += &format!(
            "{k},{},{},{},{},{},{},{},{}\n",
            qs.join(","),
            p.x * 1e3,
            p.y * 1e3,
            p.z * 1e3,
            u.w,
            u.i,
            u.j,
            u.k
        );
    }
    (csv, x)
}

/// The probe's pose on the tool in the 6-D tests: 2°, −1.5°, 3° and 3, −2, 5 mm.
fn probe() -> wirecal::model::frame::Frame {
    use wirecal::model::frame::{rot_x, rot_y, rot_z};
    wirecal::model::frame::Frame {
        r: rot_z(3f64.to_radians()) * rot_y((-1.5f64).to_radians()) * rot_x(2f64.to_radians()),
        p: nalgebra::Vector3::new(0.003, -0.002, 0.005),
    }
}

/// Item 6, second half: 6-D readings (a 6-DOF probe) in the points CSV, read
/// as the reflectors seen from the probe; noise-free, the identifier reaches
/// the rounding floor and the reflectors' frame is the probe's pose on the tool.
#[test]
fn item6_six_d_readings_identify_the_truth_and_the_probes_pose() {
    use wirecal::identify::evaluate::{self, WorldFrame};
    use wirecal::identify::{self, Measurements, Settings};
    let model = crate::fixtures::model("tracker", None);
    let cal = wirecal::model::poses::uniform(&model.rig().workspace, 60, 1);
    let ctl = wirecal::model::poses::uniform(&model.rig().workspace, 30, 2);
    let (csv, x_true) = six_d_csv(&model, &probe(), &cal, None);
    let file = Path::new("probe.csv");
    let points = wirecal::log::points_csv::parse_csv(file, &csv, &model).unwrap();
    // The virtual points are the true reflectors, to the CSV's rounding.
    let clean = crate::fixtures::simulate(&model, &x_true, &cal);
    let worst = points
        .readings
        .iter()
        .zip(&clean)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "{worst:e} m");
    let id = identify::identify(&model, &cal, &points.readings, &Settings::default()).unwrap();
    let est = &id.estimate.params;
    let data = Measurements {
        poses: &cal,
        readings: &points.readings,
    };
    let et = evaluate::transducer_errors(&model, est, &data);
    let a = evaluate::align(&model, est, &x_true, &cal, WorldFrame::RigPoints);
    let pe = evaluate::pose_errors(&model, est, &x_true, &ctl, &a);
    println!(
        "E_T {:.2e} m, aligned pose max {:.2e} m {:.2e} rad",
        et.max, pe.position_max, pe.rotation_max
    );
    assert!(et.max <= 1e-11, "{et:?}");
    assert!(
        pe.position_max <= 1e-11 && pe.rotation_max <= 1e-11,
        "{pe:?}"
    );
    // The reflectors' frame is the probe's pose on the tool (a closed form:
    // the rotation vector of the rotation the test built).
    let frame = wirecal::identify::probe::of(&model, &id.estimate).unwrap();
    let want = wirecal::model::frame::log_rotation(&probe().r);
    for i in 0..3 {
        assert!(
            (frame.rotation_rad[i] - want[i]).abs() < 1e-11,
            "{frame:?} against {want}"
        );
    }
    assert!(frame.rigid_rms_m < 1e-12, "{frame:?}");
}

/// Item 6, second half, noisy: a 6-D set imported and replayed with the
/// documented commands determines the tool's orientation, its σ in
/// report.json, the truth within 4σ; and a malformed quaternion is refused
/// naming the file, the line and the column.
#[test]
fn item6_six_d_readings_with_noise_give_the_tools_orientation_and_its_sigma() {
    let dir = scratch("six-d");
    let model = crate::fixtures::model("tracker", None);
    let cal = wirecal::model::poses::uniform(&model.rig().workspace, 40, 3);
    // A 6-DOF probe's figures: 10 µm and 50 µrad (0.003°).
    let (csv, _) = six_d_csv(&model, &probe(), &cal, Some((0.010, 50e-6, 5)));
    let file = dir.join("probe.csv");
    std::fs::write(&file, &csv).unwrap();
    let log = dir.join("probe.mcap");
    let import = |csv: &Path| {
        let (c, out, err) = import_code(csv, "tracker", &[], &log);
        (c == 0, out, err)
    };
    let (ok, stdout, err) = import(&file);
    assert!(ok, "{err}");
    assert!(stdout.contains("40 poses of tracker points"), "{stdout}");
    let (ok, _, err, json) = replay(&log, &dir.join("replay"), &["--algorithm", "nr"]);
    assert!(ok, "{err}");
    let frame = &json["splits"][0]["runs"][0]["reflector_frame"];
    let want = wirecal::model::frame::log_rotation(&probe().r);
    for i in 0..3 {
        let (got, sigma) = (
            f(&frame["rotation_rad"][i]),
            f(&frame["rotation_sigma_rad"][i]),
        );
        println!(
            "rotation {i}: {got:.6e} against {:.6e}, σ {sigma:.2e} rad",
            want[i]
        );
        assert!(sigma > 0.0 && sigma < 1e-3, "{frame}");
        assert!((got - want[i]).abs() < 4.0 * sigma, "{frame}");
    }
    // A quaternion that is not a unit one: the file, the line, the column.
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    let mut fields: Vec<String> = lines[3].split(',').map(str::to_string).collect();
    fields[10] = "0.5".into();
    lines[3] = fields.join(",");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let (ok, _, err) = import(&bad);
    assert!(!ok);
    assert!(
        err.contains("bad.csv")
            && err.contains("line 4, column 11")
            && err.contains("unit quaternion"),
        "{err}"
    );
    // Half an orientation is refused the same way.
    fields[10] = String::new();
    lines[3] = fields.join(",");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let (ok, _, err) = import(&bad);
    assert!(!ok && err.contains("line 4, column 11"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
