//! ROS 2 bags in (issue 36): bags that PyPI's `mcap-ros2-support` wrote from
//! two bench runs' joint angles, wire readings and tracker points
//! (`tools/ros2/make-bags.sh`; the bags and what the bench's replay of its
//! own logs gave, `expected.json`, are in `tests/it/inputs/ros2/`; CI writes
//! them afresh from the current bench and runs these tests on those too, by
//! `WIRECAL_ROS2_BAGS=DIR`).

use crate::fixtures::{scratch, wirecal};
use serde_json::Value;
use std::path::{Path, PathBuf};
use wirecal::identify::Estimator;
use wirecal::log::ros2::{self, BagImport, Topics, WireUnit};
use wirecal::log::{Replay, WindowOptions, replay_file};
use wirecal::model::Rig;
use wirecal::model::urdf::UrdfOptions;

/// The folder of the bags: `WIRECAL_ROS2_BAGS`, else the committed ones.
fn bags() -> PathBuf {
    std::env::var_os("WIRECAL_ROS2_BAGS").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/it/inputs/ros2"),
        PathBuf::from,
    )
}

fn expected(run: &str) -> Value {
    let text = std::fs::read_to_string(bags().join("expected.json")).unwrap();
    serde_json::from_str::<Value>(&text).unwrap()[run].clone()
}

/// Imports `bag` (or the bytes `bytes` of one) for the DOGHI stand-in on `rig` into `dir`.
fn import(dir: &Path, bag: &Path, rig: &str, topics: &Topics) -> wirecal::Result<BagImport> {
    let res = Rig::load(rig).unwrap().hardware.resolution();
    ros2::import_command(
        bag,
        "doghi",
        &UrdfOptions::default(),
        rig,
        None,
        res,
        topics,
        &dir.join("log.mcap"),
    )
}

/// The replay of an imported log, as `wirecal replay LOG` writes it: report.json and replay.json.
fn replay(dir: &Path) -> (Value, Value) {
    let out = dir.join("replay");
    wirecal::study::replay::replay_command(&dir.join("log.mcap"), Estimator::NewtonRaphson, &out)
        .unwrap();
    let read = |f: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(f)).unwrap()).unwrap()
    };
    (read("report.json"), read("replay.json"))
}

/// The replay's windows (from the first sample), poses, splits and
/// estimates are the bench's replay of its own log: the times to the ns,
/// every figure and estimate to the bit.
fn assert_same_as_bench(report: &Value, info: &Value, want: &Value) {
    assert_eq!(report["poses"], want["poses"]);
    let infeasible: Vec<&Value> = report["infeasible"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| &p["pose"])
        .collect();
    let want_infeasible: Vec<&Value> = want["infeasible"].as_array().unwrap().iter().collect();
    assert_eq!(infeasible, want_infeasible);
    let windows = info["windows"].as_array().unwrap();
    let want_windows = want["windows"].as_array().unwrap();
    assert_eq!(windows.len(), want_windows.len());
    for (w, e) in windows.iter().zip(want_windows) {
        assert!((w["start_s"].as_f64().unwrap() - e[0].as_f64().unwrap()).abs() < 1e-9);
        assert!((w["end_s"].as_f64().unwrap() - e[1].as_f64().unwrap()).abs() < 1e-9);
        assert_eq!(w["samples"], e[2], "{w} against {e}");
    }
    let splits = report["splits"].as_array().unwrap();
    let want_splits = want["splits"].as_array().unwrap();
    assert_eq!(splits.len(), want_splits.len());
    for (s, e) in splits.iter().zip(want_splits) {
        assert_eq!(s["calibration_poses"], e["calibration_poses"]);
        assert_eq!(s["before_calibration"]["rms"], e["before_rms"]);
        for (r, er) in s["runs"]
            .as_array()
            .unwrap()
            .iter()
            .zip(e["runs"].as_array().unwrap())
        {
            assert_eq!(r["method"], er["method"]);
            assert_eq!(r["calibration"]["rms"], er["rms"]);
            let params = r["parameters"].as_array().unwrap();
            assert_eq!(params.len(), er["parameters"].as_object().unwrap().len());
            for p in params {
                let name = p["name"].as_str().unwrap();
                assert_eq!(p["estimate"], er["parameters"][name], "{name}");
            }
        }
    }
}

#[test]
fn a_ros2_bag_of_a_bench_run_imports_and_replays_as_the_bench_own_log() {
    let dir = scratch("ros2-wires");
    let done = import(
        &dir,
        &bags().join("wires.mcap"),
        "isotropic",
        &Topics::default(),
    )
    .unwrap();
    assert_eq!((done.poses, done.not_measured.len()), (12, 0));
    assert!(done.warnings.is_empty(), "{:?}", done.warnings);
    assert_eq!(done.time, "times from the message headers");
    let (report, info) = replay(&dir);
    assert_same_as_bench(&report, &info, &expected("wires"));
    assert!(info["warnings"].as_array().unwrap().is_empty(), "{info}");
    assert_eq!(
        report["source"],
        "log, imported from ROS 2 bag `wires.mcap` (the joints /joint_states, the wires /wire_sensors; times from the message headers)"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn joint_names_in_a_new_order_in_every_message_read_by_name() {
    let dir = scratch("ros2-shuffled");
    let done = import(
        &dir,
        &bags().join("shuffled.mcap"),
        "isotropic",
        &Topics::default(),
    )
    .unwrap();
    assert_eq!(done.poses, 12);
    // The gripper controller's own messages on the topic name none of the arm's joints.
    assert_eq!(done.warnings.len(), 1, "{:?}", done.warnings);
    assert!(
        done.warnings[0].starts_with("skipped 63 messages on /joint_states (")
            && done.warnings[0]
                .contains("its joints [finger] lack some of the robot's [q1, q2, q3, q4, q5, q6]"),
        "{}",
        done.warnings[0]
    );
    let (report, info) = replay(&dir);
    assert_same_as_bench(&report, &info, &expected("wires"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn extra_topics_are_passed_over_and_counts_without_a_header_take_the_log_time() {
    let dir = scratch("ros2-extra");
    let topics = Topics {
        wires: "/wire_counts".into(),
        wire_unit: WireUnit::Counts,
        ..Topics::default()
    };
    let done = import(
        &dir,
        &bags().join("extra-topics.mcap"),
        "isotropic",
        &topics,
    )
    .unwrap();
    assert_eq!(done.poses, 12);
    assert!(done.warnings.is_empty(), "{:?}", done.warnings);
    assert_eq!(
        done.time,
        "times from the bag's log time: /wire_counts (std_msgs/msg/Float64MultiArray) has no header"
    );
    let (report, info) = replay(&dir);
    // Counts times the rig's resolution are the bench's readings, to the bit.
    assert_same_as_bench(&report, &info, &expected("wires"));
    let messages = &info["messages"];
    assert!(messages.get("/chatter").is_none(), "{messages}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_tracker_bag_of_points_or_poses_imports_as_the_tracker_run() {
    let dir = scratch("ros2-tracker");
    let want = expected("tracker");
    let done = import(
        &dir,
        &bags().join("tracker.mcap"),
        "tracker",
        &Topics::default(),
    )
    .unwrap();
    assert_eq!(done.poses, 10);
    // The poses the bench's tracker could see no reflector of are named, with why.
    assert_eq!(
        done.not_measured.len(),
        want["infeasible"].as_array().unwrap().len()
    );
    assert!(
        done.not_measured[0].starts_with("pose 1 at ")
            && done.not_measured[0]
                .ends_with("the tracker saw none of the reflectors while the robot stood still"),
        "{:?}",
        done.not_measured
    );
    let (report, info) = replay(&dir);
    assert_same_as_bench(&report, &info, &want);
    let poses = Topics {
        tracker: "/tracker_pose".into(),
        ..Topics::default()
    };
    let done = import(&dir, &bags().join("tracker.mcap"), "tracker", &poses).unwrap();
    assert_eq!(
        done.warnings,
        [
            "/tracker_pose carries orientations (geometry_msgs/msg/PoseStamped): only the positions are used"
        ]
    );
    let (report, info) = replay(&dir);
    assert_same_as_bench(&report, &info, &want);
    std::fs::remove_dir_all(&dir).unwrap();
}

fn poses_of(dir: &Path) -> Replay {
    replay_file(&dir.join("log.mcap"), &WindowOptions::default()).unwrap()
}

/// The poses of `part` are those of `whole` at the same times, to the bit.
fn assert_poses_of_whole(part: &Replay, whole: &Replay) {
    let n = whole.log.model.n_readings();
    for (k, w) in part.windows.iter().enumerate() {
        let i = whole
            .windows
            .iter()
            .position(|x| x.start_s == w.start_s)
            .unwrap_or_else(|| panic!("window at {} s is not the whole bag's", w.start_s));
        assert_eq!(whole.windows[i].samples, w.samples);
        assert_eq!(part.poses[k], whole.poses[i]);
        assert_eq!(
            part.readings[k * n..(k + 1) * n],
            whole.readings[i * n..(i + 1) * n]
        );
    }
}

#[test]
fn a_cut_or_damaged_bag_keeps_its_whole_poses_and_names_the_one_it_cut() {
    let dir = scratch("ros2-cut");
    let bag = bags().join("wires.mcap");
    import(&dir, &bag, "isotropic", &Topics::default()).unwrap();
    let whole = poses_of(&dir);
    assert_eq!(whole.poses.len(), 12);
    let bytes = std::fs::read(&bag).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut chunks = summary.chunk_indexes.clone();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    // The chunk holding log time `s` of the import (its times run from the
    // first sample, the bag's from its first message, 250 µs later).
    let chunk_at = |s: f64| {
        let at = chunks[0].message_start_time + (s * 1e9) as u64;
        chunks
            .iter()
            .find(|c| (c.message_start_time..=c.message_end_time).contains(&at))
            .unwrap()
            .clone()
    };
    // Cut after every third chunk: every pose that ended before the last
    // sample read is kept as it was; one still going on there (which the
    // cut may have shortened) is named, not measured.
    for c in chunks[2..chunks.len() - 1].iter().step_by(3) {
        let cut = dir.join("cut.mcap");
        std::fs::write(
            &cut,
            &bytes[..(c.chunk_start_offset + c.chunk_length) as usize],
        )
        .unwrap();
        let done = import(&dir, &cut, "isotropic", &Topics::default()).unwrap();
        assert!(
            done.warnings.iter().any(|w| w.contains("it was cut short")),
            "{:?}",
            done.warnings
        );
        let part = poses_of(&dir);
        assert_poses_of_whole(&part, &whole);
        let last = part.log.samples.last().unwrap().t_ns as f64 * 1e-9;
        let ended = whole
            .windows
            .iter()
            .filter(|w| w.end_s < last - 1e-6)
            .count();
        assert_eq!(part.poses.len(), ended, "cut at {last} s");
        assert!(done.not_measured.len() <= 1, "{:?}", done.not_measured);
        assert!(done.not_measured.iter().all(|w| w.ends_with(
            "the stationary window touches a stretch of the bag that could not be read, so it may not be whole"
        )));
    }
    // Damage in the chunk that holds the middle of the seventh pose: the
    // chunk is skipped, the pose with it, every other pose kept as it was.
    let w = &whole.windows[6];
    let c = chunk_at((w.start_s + w.end_s) / 2.0);
    let mut damaged = bytes.clone();
    let mid = (c.chunk_start_offset + c.chunk_length / 2) as usize;
    for b in &mut damaged[mid..mid + 100] {
        *b ^= 0x5a;
    }
    let bad = dir.join("damaged.mcap");
    std::fs::write(&bad, &damaged).unwrap();
    let done = import(&dir, &bad, "isotropic", &Topics::default()).unwrap();
    assert!(
        done.warnings.iter().any(|w| w.contains("is damaged")),
        "{:?}",
        done.warnings
    );
    let part = poses_of(&dir);
    assert!((9..12).contains(&part.poses.len()), "{}", part.poses.len());
    assert!(!part.windows.iter().any(|p| p.start_s == w.start_s));
    assert_poses_of_whole(&part, &whole);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn wrong_types_absent_topics_and_unknown_joints_are_refused_naming_them() {
    let dir = scratch("ros2-wrong");
    let e = import(
        &dir,
        &bags().join("wrong-type.mcap"),
        "isotropic",
        &Topics::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("wrong-type.mcap: topic /wire_sensors: the wire sensors topic is std_msgs/msg/Float32MultiArray, which wirecal cannot read as such: expected sensor_msgs/msg/JointState or std_msgs/msg/Float64MultiArray; the bag has\n  /joint_states: sensor_msgs/msg/JointState (ros2msg, 20 messages)\n  /wire_sensors: std_msgs/msg/Float32MultiArray (ros2msg, 20 messages)"),
        "{e}"
    );
    let e = import(
        &dir,
        &bags().join("wrong-definition.mcap"),
        "isotropic",
        &Topics::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("topic /joint_states: the joints topic is sensor_msgs/msg/JointState, which wirecal cannot read as such: its message definition does not match sensor_msgs/msg/JointState: its `sensor_msgs/JointState` is `std_msgs/Header header; string[] name; float32[] position;"),
        "{e}"
    );
    let wires = bags().join("wires.mcap");
    let absent = Topics {
        joints: "/nothing".into(),
        ..Topics::default()
    };
    let e = import(&dir, &wires, "isotropic", &absent)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("topic /nothing: the bag has no such topic: expected the joints on it (sensor_msgs/msg/JointState); the bag has\n  /joint_states: sensor_msgs/msg/JointState (ros2msg, 1560 messages)\n  /wire_sensors"),
        "{e}"
    );
    let unknown = Topics {
        joint_names: Some(
            ["j1", "j2", "j3", "j4", "j5", "j6"]
                .map(String::from)
                .to_vec(),
        ),
        ..Topics::default()
    };
    let e = import(&dir, &wires, "isotropic", &unknown)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("topic /joint_states: no message names all of the robot's joints: [j1, j2, j3, j4, j5, j6] are missing (the messages name [q1, q2, q3, q4, q5, q6])"),
        "{e}"
    );
    // Sensor names the wire messages do not have: every message is skipped, and the error says why.
    let unknown = Topics {
        wire_names: Some(
            ["W1", "W2", "W3", "W4", "W5", "W6"]
                .map(String::from)
                .to_vec(),
        ),
        ..Topics::default()
    };
    let e = import(&dir, &wires, "isotropic", &unknown)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("topic /wire_sensors: no joint sample has a wire reading at or shortly before it")
            && e.contains("skipped 1560 messages on /wire_sensors (")
            && e.contains("its names [S1, S2, S3, S4, S5, S6] lack some of the sensors' [W1, W2, W3, W4, W5, W6]"),
        "{e}"
    );
    // A tracker bag has no wires for a wire rig.
    let e = import(
        &dir,
        &bags().join("tracker.mcap"),
        "isotropic",
        &Topics::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("topic /wire_sensors: the bag has no such topic"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_cli_imports_a_bag_by_its_flags_and_replay_sends_a_bag_to_import() {
    let dir = scratch("ros2-cli");
    let bag = bags().join("extra-topics.mcap");
    let log = dir.join("log.mcap");
    let (ok, stdout, stderr) = wirecal(&[
        "import",
        bag.to_str().unwrap(),
        "--robot",
        "doghi",
        "--rig",
        "isotropic",
        "--wires",
        "/wire_counts",
        "--wire-unit",
        "counts",
        "-o",
        log.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("1560 samples, 12 poses measured, 0 not (times from the bag's log time"),
        "{stdout}"
    );
    let (ok, _, stderr) = wirecal(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        dir.join("r").to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let (ok, _, stderr) = wirecal(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        dir.join("x").to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        stderr.contains("this is a ROS 2 bag, not a wirecal log: import it first"),
        "{stderr}"
    );
    let (ok, _, stderr) = wirecal(&[
        "import",
        bag.to_str().unwrap(),
        "--robot",
        "doghi",
        "--rig",
        "isotropic",
        "--joint-names",
        "a,b",
        "-o",
        log.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        stderr.contains("--joint-names: expected 6 joint names, base to wrist, found 2 (a, b)"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Nothing in a bag makes the import panic: a cut bag's bytes with one to
/// four of them changed at random, 100 times, each imported (or refused).
#[test]
fn damaged_bytes_anywhere_are_refused_or_skipped_never_a_panic() {
    let dir = scratch("ros2-hostile");
    let bytes = std::fs::read(bags().join("wires.mcap")).unwrap();
    let head = &bytes[..bytes.len().min(20_000)];
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let bag = dir.join("hostile.mcap");
    for _ in 0..100 {
        let mut b = head.to_vec();
        for _ in 0..=(next() % 4) {
            let i = (next() % b.len() as u64) as usize;
            b[i] = next() as u8;
        }
        std::fs::write(&bag, &b).unwrap();
        let _ = import(&dir, &bag, "isotropic", &Topics::default());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
