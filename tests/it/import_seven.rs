//! A user's own measurements of a seven-joint arm (issue 32): the FR3's
//! readings, computed noise-free from a perturbed truth, as a wire CSV of
//! q1..q7, a tracker's points CSV and a ROS 2 bag of seven joint names,
//! each through `wirecal import` and `wirecal replay` as a user runs them;
//! the identified model reproduces readings at poses it never saw. A joint
//! map of seven entries with a coupling is read and applied, and a file of
//! another joint count is refused naming the file and the place.

use crate::fixtures::{csv_of, scratch, wirecal_code, worst_reading_gap};
use nalgebra::DVector;
use serde_json::Value;
use std::path::{Path, PathBuf};
use wirecal::model::poses::{self, Pose};
use wirecal::model::{Model, Rig, Robot};
use wirecal::truth::Perturbation;

/// A resolution far below the readings' rounding: the counts carry the
/// readings to 5e-13 m (the resolution flag has no lower bound but zero).
const RES: &str = "1e-12";

fn asset(p: &str) -> String {
    format!("{}/assets/{p}", env!("CARGO_MANIFEST_DIR"))
}

fn fr3() -> String {
    asset("robots/fr3.toml")
}

/// The FR3 on its synthesised isotropic wire rig.
fn on_wires() -> Model {
    let rig = Rig::load(&asset("rigs/fr3-isotropic.toml")).unwrap();
    Model::try_new(Robot::load(&fr3()).unwrap(), rig).unwrap()
}

/// The shipped tracker rig with a home whose reflectors face the tracker
/// (the gripper's z within 15° of +x) and ±8° about it, as tests/it/bench_seven.rs
/// builds it, written as a rig asset into `dir`: its path and the model.
fn on_the_tracker(dir: &Path) -> (PathBuf, Model) {
    let robot = Robot::load(&fr3()).unwrap();
    let ranges = robot.ranges();
    let home = poses::uniform(&ranges, 4000, 5)
        .into_iter()
        .find(|q| {
            let tool = robot.nominal_tool(q);
            tool.r[(0, 2)] > 15f64.to_radians().cos() && tool.p.x > 0.3 && tool.p.z > 0.2
        })
        .expect("a pose facing the tracker");
    let half = 8f64.to_radians();
    let deg = |v: Vec<f64>| {
        let d: Vec<String> = v.iter().map(|a| a.to_degrees().to_string()).collect();
        format!("[{}]", d.join(", "))
    };
    let lo = (home.iter().zip(&ranges)).map(|(q, r)| (q - half).max(r.0));
    let hi = (home.iter().zip(&ranges)).map(|(q, r)| (q + half).min(r.1));
    let text = std::fs::read_to_string(asset("rigs/tracker.toml")).unwrap();
    let text: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with("home_deg") {
                format!("home_deg = {}", deg(home.to_vec()))
            } else if l.starts_with("min_deg") {
                format!("min_deg = {}", deg(lo.clone().collect()))
            } else if l.starts_with("max_deg") {
                format!("max_deg = {}", deg(hi.clone().collect()))
            } else {
                l.to_string()
            }
        })
        .collect();
    let path = dir.join("fr3-tracker.toml");
    std::fs::write(&path, text.join("\n") + "\n").unwrap();
    let rig = Rig::load(path.to_str().unwrap()).unwrap();
    (path, Model::try_new(robot, rig).unwrap())
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `wirecal import DATA --robot fr3 --rig RIG [MORE…] -o OUT`: exit code, stdout, stderr.
fn import(data: &Path, rig: &str, more: &[&str], out: &Path) -> (i32, String, String) {
    let fr3 = fr3();
    let mut args = vec!["import", s(data), "--robot", &fr3, "--rig", rig];
    args.extend(more);
    args.extend(["-o", s(out)]);
    wirecal_code(&args)
}

/// `wirecal replay LOG --algorithm nr --out OUT` with one split of every
/// pose: report.json.
fn replay(log: &Path, poses: usize, out: &Path) -> Value {
    let split = format!("identification.splits=[{poses}]");
    let (code, _, stderr) = wirecal_code(&[
        "replay",
        s(log),
        "--algorithm",
        "nr",
        "--set",
        &split,
        "--out",
        s(out),
    ]);
    assert_eq!(code, 0, "{stderr}");
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

/// Every parameter as the replay's Newton–Raphson estimated it (report.json,
/// by name; a held one at its start).
fn estimated(report: &Value, model: &Model) -> DVector<f64> {
    let run = &report["splits"][0]["runs"][0];
    assert_eq!(run["method"], "nr");
    let mut x = model.nominal_params();
    for p in run["parameters"].as_array().unwrap() {
        let name = p["name"].as_str().unwrap();
        let i = model.names().iter().position(|n| n == name).unwrap();
        x[i] = p["estimate"].as_f64().unwrap();
    }
    x
}

/// The truth, the calibration poses and the unseen ones (the rig's workspace).
fn drawn(model: &Model) -> (DVector<f64>, Vec<Pose>, Vec<Pose>) {
    let truth = wirecal::truth::draw(model, &Perturbation::DEFAULT, 11);
    let ws = &model.rig().workspace;
    (truth, poses::uniform(ws, 60, 8), poses::uniform(ws, 20, 9))
}

/// The largest reading gap at the unseen poses between the replay's model and
/// the truth, printed with what it is.
fn unseen_gap(
    what: &str,
    report: &Value,
    model: &Model,
    truth: &DVector<f64>,
    unseen: &[Pose],
) -> f64 {
    let x = estimated(report, model);
    let gap = worst_reading_gap((model, &x), (model, truth), unseen);
    // The truth is far from the nominal robot: the figure measures the identification.
    let nominal = worst_reading_gap((model, &model.nominal_params()), (model, truth), unseen);
    assert!(nominal > 1e-4, "{nominal:e} m");
    let run = &report["splits"][0]["runs"][0];
    println!(
        "{what}: {} poses, E_T {:.2e} m; unseen readings within {gap:.2e} m of the truth's",
        report["splits"][0]["calibration_poses"],
        run["calibration"]["rms"].as_f64().unwrap()
    );
    gap
}

#[test]
fn a_seven_joint_wire_csv_imports_and_replays_to_the_truth() {
    let dir = scratch("import7-wires");
    let model = on_wires();
    let (truth, cal, unseen) = drawn(&model);
    let csv = dir.join("fr3.csv");
    let text = csv_of(&model, &truth, &cal, 1e-12);
    assert!(text.contains("t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,q7_deg,c1,"));
    std::fs::write(&csv, &text).unwrap();
    let log = dir.join("log.mcap");
    let rig = asset("rigs/fr3-isotropic.toml");
    let (code, stdout, stderr) = import(&csv, &rig, &["--resolution", RES], &log);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("60 stationary windows"), "{stdout}");
    let report = replay(&log, 60, &dir.join("replay"));
    let gap = unseen_gap("fr3 wires CSV", &report, &model, &truth, &unseen);
    assert!(gap <= 1e-9, "{gap:e} m");

    // Six angles for a seven-joint robot: the header names the count.
    let six: String = text
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            if f.len() < 8 {
                l.to_string()
            } else {
                [&f[..7], &f[8..]].concat().join(",")
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let bad = dir.join("six.csv");
    std::fs::write(&bad, six).unwrap();
    let (code, _, stderr) = import(&bad, &rig, &["--resolution", RES], &dir.join("six.mcap"));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("six.csv: line 2, column 8: expected header column `q7_deg`, found `c1`")
            && stderr.contains("robot `fr3` has 7 joints, the header 6 joint columns"),
        "{stderr}"
    );
    // A row of six angles under a header of seven: the row's width.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let f: Vec<String> = lines[4].split(',').map(String::from).collect();
    lines[4] = [&f[..7], &f[8..]].concat().join(",");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let (code, _, stderr) = import(&bad, &rig, &["--resolution", RES], &dir.join("six.mcap"));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains(
            "six.csv: line 5: expected 14 comma-separated fields, found 13 (t_s, 7 joint values, 6 counts)"
        ),
        "{stderr}"
    );
    assert!(!dir.join("six.mcap").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_seven_joint_tracker_points_csv_imports_and_replays_to_the_truth() {
    let dir = scratch("import7-points");
    let (rig, model) = on_the_tracker(&dir);
    let (truth, cal, unseen) = drawn(&model);
    // The long layout, written here: a row per reflector per pose, radians and metres.
    let names: Vec<&str> = model
        .rig()
        .gripper
        .iter()
        .map(|g| g.name.as_str())
        .collect();
    let mut csv = String::from(
        "pose,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,q7_rad,reflector,x_m,y_m,z_m\n",
    );
    for (k, q) in cal.iter().enumerate() {
        let qs: Vec<String> = q.iter().map(f64::to_string).collect();
        let y = wirecal::kinematics::readings(&model, &truth, q);
        for (name, p) in names.iter().zip(y.chunks(3)) {
            csv += &format!("{k},{},{name},{},{},{}\n", qs.join(","), p[0], p[1], p[2]);
        }
    }
    // wirecal's own writer gives the same header for the FR3.
    assert!(csv.starts_with(&wirecal::log::points_csv::header_of(model.robot())));
    let file = dir.join("points.csv");
    std::fs::write(&file, &csv).unwrap();
    let log = dir.join("log.mcap");
    let (code, stdout, stderr) = import(&file, s(&rig), &[], &log);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("60 poses of tracker points"), "{stdout}");
    let report = replay(&log, 60, &dir.join("replay"));
    let gap = unseen_gap("fr3 tracker points CSV", &report, &model, &truth, &unseen);
    assert!(gap <= 1e-9, "{gap:e} m");

    // A joint the robot does not have, and a joint short.
    let eight = csv.replacen("q7_rad,", "q7_rad,q8_rad,", 1);
    let eight: String = eight
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                l.to_string()
            } else {
                l.replacen(",R", ",0,R", 1)
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&file, eight).unwrap();
    let (code, _, stderr) = import(&file, s(&rig), &[], &dir.join("bad.mcap"));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("points.csv: line 1, column 9: column `q8_rad` names joint 8: robot `fr3` has 7 joints, expected q1..q7"),
        "{stderr}"
    );
    std::fs::write(&file, csv.replacen("q7_rad,", "-,", 1)).unwrap();
    let (code, _, stderr) = import(&file, s(&rig), &[], &dir.join("bad.mcap"));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("points.csv: line 1: the header has no q7 column"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A little-endian CDR message (ROS 2's encoding): alignment counts from
/// after the four-byte encapsulation header.
struct Cdr(Vec<u8>);

impl Cdr {
    fn new() -> Cdr {
        Cdr(vec![0, 1, 0, 0])
    }
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.0.extend(v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.extend(s.as_bytes());
        self.0.push(0);
    }
    fn f64s(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        for x in v {
            self.align(8);
            self.0.extend(x.to_le_bytes());
        }
    }
}

/// A `sensor_msgs/msg/JointState` stamped `t_ns` after a recording's start
/// (2025-12-18, Unix time), CDR-encoded.
fn joint_state(t_ns: u64, names: &[&str], position: &[f64]) -> Vec<u8> {
    let t = 1_766_000_000 * 1_000_000_000 + t_ns;
    let mut c = Cdr::new();
    c.u32((t / 1_000_000_000) as u32);
    c.u32((t % 1_000_000_000) as u32);
    c.string("");
    c.u32(names.len() as u32);
    for n in names {
        c.string(n);
    }
    c.f64s(position);
    c.f64s(&[]);
    c.f64s(&[]);
    c.0
}

/// The definition rosbag2 stores for `sensor_msgs/msg/JointState`.
const JOINT_STATE: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\n================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

/// A ROS 2 bag of `set` at parameters `x`: the joints on /joint_states by
/// the robot's joint names (their order turned round, a gripper finger
/// among them), the wire extensions on /wire_sensors (S1…, metres), 100 Hz,
/// a 10-sample approach and a 20-sample dwell per pose.
fn bag_of(model: &Model, x: &DVector<f64>, set: &[Pose]) -> Vec<u8> {
    let mut w = mcap::Writer::with_options(
        std::io::Cursor::new(Vec::new()),
        mcap::WriteOptions::new().profile("ros2"),
    )
    .unwrap();
    let schema = w
        .add_schema(
            "sensor_msgs/msg/JointState",
            "ros2msg",
            JOINT_STATE.as_bytes(),
        )
        .unwrap();
    let none = Default::default();
    let joints = w
        .add_channel(schema, "/joint_states", "cdr", &none)
        .unwrap();
    let wires = w
        .add_channel(schema, "/wire_sensors", "cdr", &none)
        .unwrap();
    let mut names: Vec<&str> = model
        .robot()
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    names.reverse();
    names.insert(3, "finger");
    let sensors: Vec<&str> = model
        .rig()
        .sensors
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    let (mut t, mut seq) = (0u64, 0u32);
    let mut sample = |q: &Pose, w: &mut mcap::Writer<std::io::Cursor<Vec<u8>>>| {
        let mut p: Vec<f64> = q.iter().rev().copied().collect();
        p.insert(3, 0.02);
        let r = wirecal::kinematics::readings(model, x, q);
        seq += 1;
        for (channel, msg) in [
            (wires, joint_state(t, &sensors, &r)),
            (joints, joint_state(t, &names, &p)),
        ] {
            let h = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: seq,
                log_time: t + 250_000,
                publish_time: t + 250_000,
            };
            w.write_to_known_channel(&h, &msg).unwrap();
        }
        t += 10_000_000;
    };
    let mut from = model.rig().home;
    for q in set {
        for k in 1..=10 {
            let u = k as f64 / 10.0;
            sample(
                &Pose::from_fn(q.len(), |j| from[j] + (q[j] - from[j]) * u),
                &mut w,
            );
        }
        for _ in 0..20 {
            sample(q, &mut w);
        }
        from = *q;
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

#[test]
fn a_ros2_bag_of_seven_joint_names_imports_and_replays_to_the_truth() {
    let dir = scratch("import7-bag");
    let model = on_wires();
    let (truth, cal, unseen) = drawn(&model);
    let bag = dir.join("fr3.mcap");
    std::fs::write(&bag, bag_of(&model, &truth, &cal)).unwrap();
    let log = dir.join("log.mcap");
    let rig = asset("rigs/fr3-isotropic.toml");
    let (code, stdout, stderr) = import(&bag, &rig, &["--resolution", RES], &log);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("60 poses measured, 0 not"), "{stdout}");
    let report = replay(&log, 60, &dir.join("replay"));
    let gap = unseen_gap("fr3 ROS 2 bag", &report, &model, &truth, &unseen);
    assert!(gap <= 1e-9, "{gap:e} m");
    // Eight joint names for a seven-joint robot.
    let names = "joint1,joint2,joint3,joint4,joint5,joint6,joint7,finger";
    let (code, _, stderr) = import(&bag, &rig, &["--joint-names", names], &dir.join("bad.mcap"));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("fr3.mcap: --joint-names: expected 7 joint names, base to wrist, found 8 (joint1, joint2, joint3, joint4, joint5, joint6, joint7, finger): one per joint of robot `fr3`"),
        "{stderr}"
    );
    assert!(!dir.join("bad.mcap").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_seven_entry_joint_map_with_a_coupling_is_applied_and_another_count_refused() {
    let dir = scratch("import7-map");
    let model = on_wires();
    let (truth, cal, _) = drawn(&model);
    let cal = &cal[..30];
    // The controller reports joint 6 relative to joint 7: q6 = j6 + j7, so j6 = q6 − q7.
    let text = csv_of(&model, &truth, cal, 1e-12);
    let controller: Vec<String> = text
        .lines()
        .map(|l| {
            let mut f: Vec<String> = l.split(',').map(String::from).collect();
            if let (Some(q6), Some(q7)) = (
                f.get(6).and_then(|v| v.parse::<f64>().ok()),
                f.get(7).and_then(|v| v.parse::<f64>().ok()),
            ) {
                f[6] = (q6 - q7).to_string();
            }
            f.join(",")
        })
        .collect();
    let csv = dir.join("controller.csv");
    std::fs::write(&csv, controller.join("\n")).unwrap();
    let map = r#"robot.joint_map=["j1", "j2", "j3", "j4", "j5", "j6 + j7", "j7"]"#;
    let log = dir.join("log.mcap");
    let rig = asset("rigs/fr3-isotropic.toml");
    let (code, _, stderr) = import(&csv, &rig, &["--resolution", RES, "--set", map], &log);
    assert_eq!(code, 0, "{stderr}");
    // The replay's poses are the model's joints, through the map.
    let replayed = wirecal::log::replay_file(&log, &Default::default()).unwrap();
    assert_eq!(replayed.poses.len(), cal.len());
    for (q, p) in cal.iter().zip(&replayed.poses) {
        for (a, b) in q.iter().zip(p.iter()) {
            assert!((a - b).abs() < 1e-12, "{q:?} {p:?}");
        }
    }
    // The calibrated robot records the map and reads it back.
    let out = dir.join("replay");
    replay(&log, cal.len(), &out);
    let toml = std::fs::read_to_string(out.join("calibrated-robot.toml")).unwrap();
    assert!(
        toml.contains("# The controller's joints j1..j7 to this model's q1..q7 (docs/real-data.md).\njoint_map = [\"j1\", \"j2\", \"j3\", \"j4\", \"j5\", \"j6 + j7\", \"j7\"]"),
        "{toml}"
    );
    let back = Robot::load(s(&out.join("calibrated-robot.toml"))).unwrap();
    let q = back
        .joint_map
        .unwrap()
        .to_model(&[0.0, 0.0, 0.0, -2.0, 0.0, 1.5, 0.5]);
    assert_eq!((q[5], q[6]), (2.0, 0.5));

    // A map naming j8 on the seven-joint arm, from a scenario file.
    let settings = dir.join("settings.toml");
    std::fs::write(
        &settings,
        "name = \"mine\"\n[robot]\njoint_map = [\"j1\", \"j2\", \"j3\", \"j4\", \"j5\", \"j6 + j8\", \"j7\"]\n",
    )
    .unwrap();
    let more = ["--resolution", RES, "--scenario", s(&settings)];
    let (code, _, stderr) = import(&csv, &rig, &more, &dir.join("bad.mcap"));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("settings.toml")
            && stderr.contains("entry 6 (`j6 + j8`, model joint q6): expected a controller joint j1..j7, found `j8`"),
        "{stderr}"
    );
    // A six-entry map on the seven-joint arm, by --set.
    let six = r#"robot.joint_map=["j1", "j2", "j2 + j3", "j4", "j5", "j6"]"#;
    let (code, _, stderr) = import(
        &csv,
        &rig,
        &["--resolution", RES, "--set", six],
        &dir.join("bad.mcap"),
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains(&format!("--set `{six}`: expected 7 entries, one per joint of robot `fr3` (controller joints j1..j7), found 6")),
        "{stderr}"
    );
    // Replayed with it: the log's robot has seven joints.
    let (code, _, stderr) =
        wirecal_code(&["replay", s(&log), "--set", six, "--out", s(&dir.join("r6"))]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("expected 7 entries, one per joint of robot `fr3`"),
        "{stderr}"
    );
    // A robot asset whose own map has six entries for its seven joints.
    let text = std::fs::read_to_string(fr3()).unwrap().replacen(
        "\nname = \"fr3\"\n",
        "\nname = \"fr3\"\njoint_map = [\"j1\", \"j2\", \"j3\", \"j4\", \"j5\", \"j6\"]\n",
        1,
    );
    let robot = dir.join("fr3-mapped.toml");
    std::fs::write(&robot, text).unwrap();
    let e = Robot::load(s(&robot)).unwrap_err().to_string();
    assert!(
        e.contains("fr3-mapped.toml: joint_map (line ")
            && e.contains("expected 7 entries, one per joint of robot `fr3`"),
        "{e}"
    );
    assert!(!dir.join("bad.mcap").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A prismatic joint's column in a points CSV is its travel in metres
/// beside angles in degrees; an angle unit on it is refused naming the joint.
#[test]
fn a_points_csv_takes_a_prismatic_joint_in_metres() {
    let scara = Robot::load(&asset("robots/hsr065.urdf")).unwrap();
    let mut rig = Rig::load("tracker").unwrap();
    rig.home = Pose::zeros(4);
    rig.workspace = scara.ranges();
    rig.prismatic_joints = scara.prismatic_joints();
    let model = Model::try_new(scara, rig).unwrap();
    let q = Pose::from([0.5, -0.25, 0.1, 0.75]);
    let y = wirecal::kinematics::readings(&model, &model.nominal_params(), &q);
    let mut csv = String::from("pose,q1_deg,q2_deg,q3_m,q4_deg,reflector,x_m,y_m,z_m\n");
    for (name, p) in ["R1", "R2", "R3"].iter().zip(y.chunks(3)) {
        let d = |v: f64| v.to_degrees();
        csv += &format!(
            "0,{},{},0.1,{},{name},{},{},{}\n",
            d(0.5),
            d(-0.25),
            d(0.75),
            p[0],
            p[1],
            p[2]
        );
    }
    let file = Path::new("scara.csv");
    let points = wirecal::log::points_csv::parse_csv(file, &csv, &model).unwrap();
    assert_eq!(points.poses[0][2], 0.1);
    assert!((points.poses[0][3] - 0.75).abs() < 1e-15);
    let e = wirecal::log::points_csv::parse_csv(file, &csv.replace("q3_m", "q3_deg"), &model)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("scara.csv: line 1, column 4: column `q3_deg`: joint 3 of robot `hsr065` is prismatic: expected its travel in metres, q3_m, whatever the angles' unit"),
        "{e}"
    );
}
