//! `wirecal import` of a ROS 2 bag (docs/ros2.md): a 10-minute session at
//! 100 Hz, joint states and six wire sensors as `sensor_msgs/msg/JointState`
//! (60,000 messages each; 200 poses, a 1 s move and a 2 s dwell each), read,
//! decoded, windowed and written as a wirecal log. The bag is written once,
//! outside the timing, with the `mcap` crate and `cdr-encoding`'s serializer.

use criterion::{Criterion, criterion_group, criterion_main};
use serde::Serialize;
use std::collections::BTreeMap;
use wirecal::log::ros2::{self, Topics};
use wirecal::model::Model;
use wirecal::model::Rig;
use wirecal::model::Robot;
use wirecal::model::poses::{self, Pose};
use wirecal::model::urdf::UrdfOptions;

const JOINT_STATE: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\
================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

#[derive(Serialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Serialize)]
struct Header<'a> {
    stamp: Time,
    frame_id: &'a str,
}

#[derive(Serialize)]
struct JointState<'a> {
    header: Header<'a>,
    name: &'a [String],
    position: &'a [f64],
    velocity: &'a [f64],
    effort: &'a [f64],
}

fn cdr(m: &JointState) -> Vec<u8> {
    let mut v = vec![0, 1, 0, 0];
    v.extend(cdr_encoding::to_vec::<_, byteorder::LittleEndian>(m).unwrap());
    v
}

/// A 10-minute session of the DOGHI stand-in on the isotropic rig, its
/// readings the nominal model's, as a ROS 2 bag.
fn session(path: &std::path::Path) -> usize {
    let model = Model::new(
        Robot::load("doghi").unwrap(),
        Rig::load("isotropic").unwrap(),
    );
    let x = model.nominal_params();
    let set = poses::uniform(&model.rig().workspace, 200, 36);
    let joints: Vec<String> = model
        .robot()
        .joints
        .iter()
        .map(|j| j.name.clone())
        .collect();
    let sensors: Vec<String> = model.rig().sensors.iter().map(|s| s.name.clone()).collect();
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let schema = w
        .add_schema(
            "sensor_msgs/msg/JointState",
            "ros2msg",
            JOINT_STATE.as_bytes(),
        )
        .unwrap();
    let none = BTreeMap::new();
    let jc = w
        .add_channel(schema, "/joint_states", "cdr", &none)
        .unwrap();
    let wc = w
        .add_channel(schema, "/wire_sensors", "cdr", &none)
        .unwrap();
    let (mut k, mut from) = (0u32, model.rig().home);
    let mut put = |q: &Pose, k: &mut u32| {
        let t_ns = 1_766_000_000_000_000_000 + u64::from(*k) * 10_000_000;
        let stamp = || Time {
            sec: (t_ns / 1_000_000_000) as i32,
            nanosec: (t_ns % 1_000_000_000) as u32,
        };
        let r = wirecal::kinematics::readings(&model, &x, q);
        for (ch, names, values) in [(jc, &joints, &q[..]), (wc, &sensors, &r[..])] {
            let m = JointState {
                header: Header {
                    stamp: stamp(),
                    frame_id: "",
                },
                name: names,
                position: values,
                velocity: &[],
                effort: &[],
            };
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: *k + 1,
                log_time: t_ns,
                publish_time: t_ns,
            };
            w.write_to_known_channel(&header, &cdr(&m)).unwrap();
        }
        *k += 1;
    };
    for to in &set {
        for s in 1..=100 {
            let u = f64::from(s) / 100.0;
            let b = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            let q = Pose::from_fn(to.len(), |j| from[j] + (to[j] - from[j]) * b);
            put(&q, &mut k);
        }
        for _ in 0..200 {
            put(to, &mut k);
        }
        from = *to;
    }
    w.finish().unwrap();
    k as usize
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("wirecal-ros2-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bag = dir.join("session.mcap");
    let samples = session(&bag);
    let out = dir.join("log.mcap");
    let import = || {
        ros2::import_command(
            &bag,
            "doghi",
            &UrdfOptions::default(),
            "isotropic",
            None,
            1e-6,
            &Topics::default(),
            &out,
        )
        .unwrap()
    };
    let done = import();
    eprintln!(
        "bag: {samples} joint and wire messages each, {} bytes; import: {} samples, {} poses, log {} bytes",
        std::fs::metadata(&bag).unwrap().len(),
        done.samples,
        done.poses,
        std::fs::metadata(&out).unwrap().len()
    );
    let mut g = c.benchmark_group("ros2");
    g.sample_size(10);
    g.bench_function("import_10min_100hz", |b| b.iter(import));
    g.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

criterion_group!(benches, bench);
criterion_main!(benches);
