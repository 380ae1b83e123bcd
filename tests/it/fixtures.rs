//! Fixtures shared by the tests: the shipped models, model-made readings, the
//! default identifiable subset, bench visits, log metadata, scratch folders and
//! the command line.

use nalgebra::{DVector, Vector3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::path::{Path, PathBuf};
use std::process::Command;
use wirecal::bench::{Bench, Sample, Visit};
use wirecal::identify::{self, Estimate, Measurements, NewtonOptions, Settings};
use wirecal::identify::{Analysis, Priority};
use wirecal::kinematics;
use wirecal::log::{Origin, RunMetadata, asset_sources};
use wirecal::model::Model;
use wirecal::model::Robot;
use wirecal::model::poses::Pose;
use wirecal::model::{Rig, SensorHardware};

/// The DOGHI stand-in.
pub fn robot() -> Robot {
    Robot::load("doghi").unwrap()
}

/// The DOGHI stand-in on a rig (a shipped name or a file), optionally cut to its first `sensors`.
pub fn model(rig: &str, sensors: Option<usize>) -> Model {
    let mut r = Rig::load(rig).unwrap();
    if let Some(n) = sensors {
        r = r.with_sensors(n).unwrap();
    }
    Model::new(robot(), r)
}

/// Asserts that two rigs are equal field for field (a rig read back from its TOML).
pub fn assert_same_rig(back: &Rig, rig: &Rig) {
    assert_eq!(back.name, rig.name);
    assert_eq!(back.description, rig.description);
    assert_eq!(back.layout, rig.layout);
    assert_eq!(back.home, rig.home);
    assert_eq!(back.workspace, rig.workspace);
    assert_eq!(back.ground, rig.ground);
    assert_eq!(back.gripper, rig.gripper);
    assert_eq!(back.sensors, rig.sensors);
    assert_eq!(back.structure, rig.structure);
    assert_eq!(back.hardware, rig.hardware);
}

/// The DOGHI stand-in on a shipped rig whose sensors are `hardware`.
pub fn model_with(rig: &str, hardware: SensorHardware) -> Model {
    let mut r = Rig::load(rig).unwrap();
    r.hardware = hardware;
    Model::new(robot(), r)
}

/// The test setup most identifier tests start from: the true parameters
/// drawn with the default perturbation from `truth_seed`, `n` poses drawn
/// uniformly in the rig's workspace from `pose_seed`, and the noise-free
/// readings of the one at the other ([`simulate`], pose-major), in that order.
pub fn drawn(
    model: &Model,
    truth_seed: u64,
    n: usize,
    pose_seed: u64,
) -> (DVector<f64>, Vec<Pose>, Vec<f64>) {
    let truth = wirecal::truth::draw(model, &wirecal::truth::Perturbation::DEFAULT, truth_seed);
    let poses = wirecal::model::poses::uniform(&model.rig().workspace, n, pose_seed);
    let readings = simulate(model, &truth, &poses);
    (truth, poses, readings)
}

/// The model's readings at parameters `x`, pose-major.
pub fn simulate(model: &Model, x: &DVector<f64>, poses: &[Pose]) -> Vec<f64> {
    poses
        .iter()
        .flat_map(|q| kinematics::readings(model, x, q))
        .collect()
}

/// `clean` plus Gaussian noise of `sigma`, drawn in order from `seed`.
pub fn noisy(clean: &[f64], sigma: f64, seed: u64) -> Vec<f64> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma).unwrap();
    clean.iter().map(|r| r + noise.sample(&mut rng)).collect()
}

/// The identifiability analysis over `poses` at nominal, in `priority` order.
pub fn analyse(model: &Model, poses: &[Pose], priority: &str) -> Analysis {
    let p: Priority = priority.parse().unwrap();
    wirecal::identify::analyse(
        model,
        &model.nominal_params(),
        poses,
        &p,
        wirecal::identify::RTOL,
    )
    .unwrap()
}

/// The identifiable subset the front door estimates by default.
pub fn subset(model: &Model, poses: &[Pose]) -> Vec<usize> {
    identify::identifiable(model, poses, &Settings::default())
        .unwrap()
        .selected
}

/// The largest difference between the readings of `a` at parameters `xa`
/// and of `b` at `xb` over `poses`, m.
pub fn worst_reading_gap(
    (a, xa): (&Model, &DVector<f64>),
    (b, xb): (&Model, &DVector<f64>),
    poses: &[Pose],
) -> f64 {
    poses
        .iter()
        .flat_map(|q| {
            let (ra, rb) = (
                kinematics::readings(a, xa, q),
                kinematics::readings(b, xb, q),
            );
            ra.into_iter().zip(rb).map(|(u, v)| (u - v).abs())
        })
        .fold(0.0, f64::max)
}

/// Every pose visited in turn: the visits and the samples taken along the way.
pub fn visit_all(bench: &mut Bench, poses: &[Pose]) -> (Vec<Visit>, Vec<Sample>) {
    let mut samples = Vec::new();
    let visits = poses
        .iter()
        .map(|q| {
            bench
                .visit_sampled(q, &mut |s| samples.push(s.clone()))
                .unwrap()
        })
        .collect();
    (visits, samples)
}

/// Run metadata for the DOGHI stand-in on the shipped isotropic rig's six sensors.
pub fn metadata(origin: Origin, sample_rate: f64) -> RunMetadata {
    let (robot, rig) = asset_sources("doghi", "isotropic").unwrap();
    RunMetadata::new(origin, &robot, &rig, 6, sample_rate)
}

/// An empty folder of this test's own, named after `name` (each test its own
/// name): in the target's temporary folder, emptied at the test's start, so
/// that a run leaves one folder per test for a failure to be read in, not one
/// per run in the system's temporary folder.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("scratch")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The `wirecal` command, run as a user would: whether it succeeded, its stdout, its stderr.
pub fn wirecal(args: &[&str]) -> (bool, String, String) {
    wirecal_env(&[], args)
}

/// As [`wirecal`], with the environment variables `env` set.
pub fn wirecal_env(env: &[(&str, &str)], args: &[&str]) -> (bool, String, String) {
    let (code, stdout, stderr) = wirecal_code_env(env, args);
    (code == 0, stdout, stderr)
}

/// As [`wirecal`], with the exit code instead of success (README, "Exit codes").
pub fn wirecal_code(args: &[&str]) -> (i32, String, String) {
    wirecal_code_env(&[], args)
}

fn wirecal_code_env(env: &[(&str, &str)], args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_wirecal"))
        .args(args)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    (
        out.status
            .code()
            .expect("wirecal exited, not killed by a signal"),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `wirecal import CSV --robot doghi --rig RIG [MORE…] -o OUT`, run as a
/// user would: its exit code, stdout and stderr.
pub fn import_code(csv: &Path, rig: &str, more: &[&str], out: &Path) -> (i32, String, String) {
    let (csv, out) = (csv.to_str().unwrap(), out.to_str().unwrap());
    let mut args = vec!["import", csv, "--robot", "doghi", "--rig", rig];
    args.extend(more);
    args.extend(["-o", out]);
    wirecal_code(&args)
}

/// A real rig's CSV export of `set` at parameters `x`: a 30-sample approach and
/// a 40-sample dwell per pose, the angles in degrees (a prismatic joint's
/// travel in metres), counts at resolution `res` m.
pub fn csv_of(model: &Model, x: &DVector<f64>, set: &[Pose], res: f64) -> String {
    let joints = &model.robot().joints;
    let prismatic = |j: usize| joints[j].kind == wirecal::model::JointKind::Prismatic;
    let q: Vec<String> = (0..joints.len())
        .map(|j| format!("q{}_{}", j + 1, if prismatic(j) { "m" } else { "deg" }))
        .collect();
    let c: Vec<String> = (1..=model.n_sensors()).map(|i| format!("c{i}")).collect();
    let mut s = format!("# a real rig's log\nt_s,{},{}\n", q.join(","), c.join(","));
    let mut t = 0.0;
    let mut row = |q: &Pose, s: &mut String| {
        let r = wirecal::kinematics::readings(model, x, q);
        let qs: Vec<String> = (q.iter().enumerate())
            .map(|(j, v)| {
                if prismatic(j) {
                    format!("{v}")
                } else {
                    format!("{}", v.to_degrees())
                }
            })
            .collect();
        let cs: Vec<String> = r.iter().map(|v| format!("{}", (v / res).round())).collect();
        s.push_str(&format!("{t:.2},{},{}\n", qs.join(","), cs.join(",")));
        t += 0.01;
    };
    let mut from = model.rig().home;
    for q in set {
        for k in 1..30 {
            let u = k as f64 / 30.0;
            let m = Pose::from_fn(q.len(), |j| from[j] + (q[j] - from[j]) * u);
            row(&m, &mut s);
        }
        for _ in 0..40 {
            row(q, &mut s);
        }
        from = *q;
    }
    s
}

/// `wirecal run` of the default scenario cut to 12 poses (one split of 10, no
/// expectations, 2 targets), into `out`, with `more` `--set` overrides:
/// whether it succeeded, and its stderr.
pub fn small_run(out: &std::path::Path, more: &[&str]) -> (bool, String) {
    let mut args = vec![
        "run",
        "--set",
        "poses.count=12",
        "--set",
        "targets.count=2",
        "--set",
        "identification.splits=[10]",
        "--set",
        "expect=[]",
    ];
    for m in more {
        args.extend(["--set", m]);
    }
    let out = out.to_str().unwrap();
    args.extend(["--out", out]);
    let (ok, _, err) = wirecal(&args);
    (ok, err)
}

/// Newton–Raphson with its default options on the default identifiable
/// subset of `poses`: the subset and the estimate.
pub fn newton(model: &Model, poses: &[Pose], readings: &[f64]) -> (Vec<usize>, Estimate) {
    let sel = subset(model, poses);
    let data = Measurements { poses, readings };
    let est = identify::newton_raphson(model, &data, &sel, &NewtonOptions::default()).unwrap();
    (sel, est)
}

/// A unit cube, ASCII STL, two facets per face are not needed for the hull:
/// the eight corners as vertices of a few facets suffice.
pub fn cube_stl() -> String {
    let c = |i: usize| {
        let s = |b: usize| if i >> b & 1 == 0 { -0.5 } else { 0.5 };
        format!("vertex {} {} {}", s(0), s(1), s(2))
    };
    let mut out = String::from("solid cube\n");
    for (a, b, d) in [(0, 1, 2), (3, 5, 6), (7, 4, 0), (1, 6, 4)] {
        out += &format!(
            "facet normal 0 0 0\nouter loop\n{}\n{}\n{}\nendloop\nendfacet\n",
            c(a),
            c(b),
            c(d)
        );
    }
    out + "endsolid cube\n"
}

/// A sweep small enough for the tests: the portal on two sensors and the
/// isotropic rig, noise-free, 20 poses, 3 trials (2 with `--quick`).
pub const SWEEP: &str = r#"
name = "tiny-sweep"
seed = 11
[poses]
count = 20
[physics]
ideal = true
[identification]
algorithms = ["nr"]
# 2 portal sensors × 20 poses: 40 readings for the 32 identifiable parameters.
splits = [20]
[sweep]
configs = [{ asset = "portal", sensors = 2 }, { asset = "isotropic" }]
trials = 3
quick_trials = 2
[[expect]]
index = "E_Spos"
config = { asset = "isotropic" }
over_trials = "max"
max = 1e-3
"#;

/// Closest distance between segments `p0p1` and `q0q1` (Ericson, *Real-Time
/// Collision Detection* §5.1.9: the lines' closest parameters, clamped), for
/// tests that judge wires without the bench's own geometry.
pub fn segment_distance(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> f64 {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    let (s, t) = if a <= 1e-300 && e <= 1e-300 {
        (0.0, 0.0)
    } else if a <= 1e-300 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= 1e-300 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let den = a * e - b * b;
            let mut s = if den > 0.0 {
                ((b * f - c * e) / den).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}
