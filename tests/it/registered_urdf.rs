//! The figure as a user gets it, made outside wirecal: a run's exported
//! `calibrated-robot.urdf` and the shipped `assets/robots/doghi.urdf` read
//! with urdf-rs and moved by a forward kinematics written here, each
//! registered here on the run's touch-ups (the encoder angles and known
//! points in `report.json`, what a user's controller records) by the
//! 4-point method (and, when the run teaches it, the tool's orientation by
//! the 6-point method) and a Kabsch fit written here, and held against the
//! bench's true tool positions read from the log's `/truth/gripper`
//! channel at each measured dwell. The RMS errors over the calibration and
//! control poses are those `report.json` reports.

use crate::fixtures::{scratch, wirecal};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Unit, Vector3};
use serde_json::Value;
use std::path::Path;

/// A rigid transform as a rotation and a translation.
type Rt = (Matrix3<f64>, Vector3<f64>);

fn rpy(v: [f64; 3]) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(v[0], v[1], v[2]).matrix()
}

/// The URDF's chain from its root to its last link: the flange (the frame
/// of the sixth moving joint's child at `q`) and the tip's frame.
fn urdf_fk(robot: &urdf_rs::Robot, q: &[f64; 6]) -> (Rt, Rt) {
    let tip = &robot.links.last().unwrap().name;
    let mut chain = Vec::new();
    let mut link = tip.clone();
    while let Some(j) = robot.joints.iter().find(|j| j.child.link == link) {
        chain.push(j);
        link = j.parent.link.clone();
    }
    chain.reverse();
    let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
    let mut flange = None;
    let mut k = 0;
    for j in chain {
        p += r * Vector3::from(j.origin.xyz.0);
        r *= rpy(j.origin.rpy.0);
        if matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
        ) {
            let axis = Unit::new_normalize(Vector3::from(j.axis.xyz.0));
            r *= Rotation3::from_axis_angle(&axis, q[k]).matrix();
            k += 1;
            if k == 6 {
                flange = Some((r, p));
            }
        }
    }
    assert_eq!(k, 6, "a 6R chain");
    (flange.unwrap(), (r, p))
}

/// `T` with `T·a_i ≈ b_i`, least squares (Kabsch).
fn kabsch(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Rt {
    let n = a.len() as f64;
    let (ca, cb) = (
        a.iter().sum::<Vector3<f64>>() / n,
        b.iter().sum::<Vector3<f64>>() / n,
    );
    let h: Matrix3<f64> = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p - ca) * (q - cb).transpose())
        .sum();
    let svd = h.svd(true, true);
    let (u, v) = (svd.u.unwrap(), svd.v_t.unwrap().transpose());
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    (r, cb - r * ca)
}

/// The registered tool: `W·F(q)·[R, t]`, from the touch-ups. The 4-point
/// method with the fixed point eliminated: `(R_k − R̄)·t = −(p_k − p̄)`.
struct Registered {
    w: Rt,
    tool: Rt,
}

/// The 6-point method's two touches: the encoder angles at which the points
/// `lever` along the tool's x and z axes touched the 4-point method's point.
struct AxisTouches {
    lever: f64,
    x: [f64; 6],
    z: [f64; 6],
}

fn register(
    robot: &urdf_rs::Robot,
    tcp: &[[f64; 6]],
    axes: Option<&AxisTouches>,
    base: &[([f64; 6], Vector3<f64>)],
) -> Registered {
    let flanges: Vec<Rt> = tcp.iter().map(|q| urdf_fk(robot, q).0).collect();
    let n = flanges.len() as f64;
    let rbar = flanges.iter().map(|f| f.0).sum::<Matrix3<f64>>() / n;
    let pbar = flanges.iter().map(|f| f.1).sum::<Vector3<f64>>() / n;
    let mut a = DMatrix::zeros(3 * flanges.len(), 3);
    let mut b = DVector::zeros(3 * flanges.len());
    for (k, (r, p)) in flanges.iter().enumerate() {
        a.view_mut((3 * k, 0), (3, 3)).copy_from(&(r - rbar));
        b.rows_mut(3 * k, 3).copy_from(&-(p - pbar));
    }
    let t = a.svd(true, true).solve(&b, 1e-14).unwrap();
    let t = Vector3::new(t[0], t[1], t[2]);
    let at: Vec<Vector3<f64>> = base
        .iter()
        .map(|(q, _)| {
            let (r, p) = urdf_fk(robot, q).0;
            r * t + p
        })
        .collect();
    let known: Vec<Vector3<f64>> = base.iter().map(|(_, c)| *c).collect();
    let w = kabsch(&at, &known);
    let rotation = match axes {
        // Each axis in the flange frame from where its point met the
        // touched point c (the mean of the 4-point method's TCPs).
        Some(a) => {
            let c = rbar * t + pbar;
            let axis = |q: &[f64; 6]| {
                let (r, p) = urdf_fk(robot, q).0;
                (r.transpose() * (c - p) - t) / a.lever
            };
            let x = axis(&a.x).normalize();
            let z = axis(&a.z);
            let z = (z - x * x.dot(&z)).normalize();
            Matrix3::from_columns(&[x, z.cross(&x), z])
        }
        // The tool's orientation as the file has it: flange to tip.
        None => {
            let ((fr, _), (tr, _)) = urdf_fk(robot, &[0.0; 6]);
            fr.transpose() * tr
        }
    };
    Registered {
        w,
        tool: (rotation, t),
    }
}

impl Registered {
    fn tool_at(&self, robot: &urdf_rs::Robot, q: &[f64; 6]) -> Rt {
        let (fr, fp) = urdf_fk(robot, q).0;
        let (r, p) = (fr * self.tool.0, fr * self.tool.1 + fp);
        (self.w.0 * r, self.w.0 * p + self.w.1)
    }
}

fn pose6(v: &Value) -> [f64; 6] {
    std::array::from_fn(|j| v[j].as_f64().unwrap())
}

/// Each measured dwell of the log: the joint encoders and the true gripper
/// frame at the last samples up to its end, in visit order.
fn dwells(log: &Path) -> Vec<([f64; 6], Rt)> {
    let bytes = std::fs::read(log).unwrap();
    let (mut ends, mut encoder, mut truth) = (Vec::new(), Vec::new(), Vec::new());
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.as_str();
        if !["/pose/marker", "/joint/encoder", "/truth/gripper"].contains(&topic) {
            continue;
        }
        let v: Value = serde_json::from_slice(&m.data).unwrap();
        let t = v["t_s"].as_f64().unwrap();
        match topic {
            "/pose/marker" => {
                if v["event"] == "dwell_end" && v["measured"] == true {
                    ends.push(t);
                }
            }
            "/joint/encoder" => encoder.push((t, pose6(&v["position_rad"]))),
            _ => {
                let p = &v["position_m"];
                let o = &v["orientation_xyzw"];
                let f = |i: usize| o[i].as_f64().unwrap();
                let quat = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    f(3),
                    f(0),
                    f(1),
                    f(2),
                ));
                let r = *quat.to_rotation_matrix().matrix();
                let pos = Vector3::from_fn(|i, _| p[i].as_f64().unwrap());
                truth.push((t, (r, pos)));
            }
        }
    }
    fn last<T>(t: f64, v: &[(f64, T)]) -> usize {
        v.partition_point(|s| s.0 <= t) - 1
    }
    ends.iter()
        .map(|&t| (encoder[last(t, &encoder)].1, truth[last(t, &truth)].1))
        .collect()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn the_exported_urdf_registered_outside_wirecal_gives_the_reported_figures() {
    registered_outside_wirecal("registered-urdf", 0.0);
}

#[test]
fn the_exported_urdf_with_its_orientation_taught_outside_wirecal_gives_the_reported_figures() {
    registered_outside_wirecal("registered-urdf-6p", 120.0);
}

/// Runs a small default run whose registration teaches the tool's
/// orientation over `orientation_mm` (0: not taught), registers both URDFs
/// here and checks the reported figures.
fn registered_outside_wirecal(name: &str, orientation_mm: f64) {
    let dir = scratch(name);
    let out = dir.join("run");
    let orientation = format!("registration.orientation_mm={orientation_mm}");
    let (ok, _, err) = wirecal(&[
        "run",
        "--set",
        &orientation,
        "--set",
        "poses.count=24",
        "--set",
        "identification.splits=[16]",
        "--set",
        "targets.count=2",
        "--set",
        "outputs.rrd=false",
        "--set",
        "outputs.plots=false",
        "--set",
        "outputs.iso9283=false",
        "--set",
        "expect=[]",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let reg = &report["registered"];
    let n_cal = reg["calibration_poses"].as_u64().unwrap() as usize;
    let tcp: Vec<[f64; 6]> = reg["touches"]["tcp"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| pose6(&t["q"]))
        .collect();
    let base: Vec<([f64; 6], Vector3<f64>)> = reg["touches"]["base"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            let p = &t["point"];
            (
                pose6(&t["q"]),
                Vector3::from_fn(|i, _| p[i].as_f64().unwrap()),
            )
        })
        .collect();
    assert_eq!((tcp.len(), base.len()), (4, 4));
    let axes = reg["touches"].get("orientation").map(|o| AxisTouches {
        lever: o["lever"].as_f64().unwrap(),
        x: pose6(&o["x"]["q"]),
        z: pose6(&o["z"]["q"]),
    });
    assert_eq!(axes.is_some(), orientation_mm > 0.0);
    let dwells = dwells(&out.join("log.mcap"));
    assert_eq!(dwells.len(), report["poses"].as_u64().unwrap() as usize);
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robots/doghi.urdf");
    for (file, key) in [
        (Path::new(shipped).to_path_buf(), "nominal"),
        (out.join("calibrated-robot.urdf"), "calibrated"),
    ] {
        let robot = urdf_rs::read_file(&file).unwrap();
        let r = register(&robot, &tcp, axes.as_ref(), &base);
        let errors: Vec<(f64, f64)> = dwells
            .iter()
            .map(|(q, (tr, tp))| {
                let (r, p) = r.tool_at(&robot, q);
                let angle = Rotation3::from_matrix_unchecked(tr.transpose() * r).angle();
                ((p - tp).norm(), angle)
            })
            .collect();
        let (cal, ctl) = errors.split_at(n_cal);
        for (set, e) in [("calibration", cal), ("control", ctl)] {
            let pos: Vec<f64> = e.iter().map(|e| e.0).collect();
            let rot: Vec<f64> = e.iter().map(|e| e.1).collect();
            let reported = &reg[set][key];
            let (want_p, want_r) = (
                reported["position"]["rms"].as_f64().unwrap(),
                reported["rotation"]["rms"].as_f64().unwrap(),
            );
            println!(
                "{key}, {set} ({} poses): here {:.4} mm / {:.3} mrad, reported {:.4} mm / {:.3} mrad",
                e.len(),
                rms(&pos) * 1e3,
                rms(&rot) * 1e3,
                want_p * 1e3,
                want_r * 1e3
            );
            assert_eq!(reg[set]["poses"].as_u64().unwrap() as usize, e.len());
            // The last sample of a dwell and its end differ by the settled
            // joints' creep (below 1e-9 rad a step), far under a micrometre.
            assert!((rms(&pos) - want_p).abs() < 1e-6, "{key} {set}");
            assert!((rms(&rot) - want_r).abs() < 1e-5, "{key} {set}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
