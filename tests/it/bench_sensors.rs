//! The wire sensors as a real rig has them: quantised counts, repeatability,
//! zeroing, sampling, determinism, and infeasible poses reported with a reason.

use crate::fixtures::{model, model_with, visit_all};
use std::path::{Path, PathBuf};
use wirecal::ErrorKind;
use wirecal::bench::Owner;
use wirecal::bench::{Bench, Infeasible, Outcome, Phase, PhysicsConfig};
use wirecal::model::Model;
use wirecal::model::poses::{self, Pose};
use wirecal::model::{Rig, SensorHardware};
use wirecal::model::{Shape, Source};
use wirecal::truth::{Perturbation, Truth};

fn poses(model: &Model, n: usize, seed: u64) -> Vec<Pose> {
    poses::uniform(&model.rig().workspace, n, seed)
}

#[test]
fn readings_are_whole_counts_of_the_resolution() {
    // A coarse encoder (1.57 mm a count) makes the steps plain; without the
    // samples' white noise the hold's samples agree, so their mean is a count.
    let hw = SensorHardware {
        counts_per_rev: 100,
        sample_noise: 0.0,
        ..SensorHardware::default()
    };
    let model = model_with("portal", hw);
    let res = hw.resolution();
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    let mut bench = Bench::new(&model, &truth, &PhysicsConfig::default(), 2).unwrap();
    let mut n = 0;
    let mut spread: f64 = 0.0;
    for q in poses(&model, 12, 3) {
        let v = bench.visit(&q).unwrap();
        let Outcome::Measured(r) = &v.outcome else {
            continue;
        };
        for ((m, c), w) in r.metres.iter().zip(&r.counts).zip(&v.truth.wires) {
            let k = m / res;
            assert!((k - k.round()).abs() < 1e-9, "{m} m is {k} counts");
            assert_eq!(*m, *c as f64 * res);
            // The true length change is not quantised: the reading differs from it.
            spread = spread.max((m - w.length).abs());
            n += 1;
        }
    }
    assert!(n >= 24, "only {n} readings");
    assert!(spread > 0.0);
}

#[test]
fn two_runs_are_identical_to_the_bit() {
    let model = model("portal", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 7);
    let set = poses(&model, 6, 8);
    let run = |seed: u64| {
        let mut bench = Bench::new(&model, &truth, &PhysicsConfig::default(), seed).unwrap();
        visit_all(&mut bench, &set)
    };
    let (a, sa) = run(11);
    let (b, sb) = run(11);
    let bits = |v: &[wirecal::bench::Visit]| -> Vec<u64> {
        v.iter()
            .flat_map(|v| {
                let r: Vec<u64> = v
                    .readings()
                    .unwrap_or(&[])
                    .iter()
                    .map(|x| x.to_bits())
                    .collect();
                let q: Vec<u64> = v.truth.q.iter().map(|x| x.to_bits()).collect();
                r.into_iter().chain(q)
            })
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    // Another noise seed gives other readings.
    let (c, _) = run(12);
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn repeated_visits_scatter_by_the_repeatability() {
    let model = model("portal", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    // The sensors' own scatter: the robot's joint repeatability held off (at
    // the default 0.4–1 mrad it would dominate; the same pose leaves the lost
    // motion unchanged).
    let physics = PhysicsConfig {
        joint_repeatability: vec![0.0; 6],
        ..PhysicsConfig::default()
    };
    let mut bench = Bench::new(&model, &truth, &physics, 5).unwrap();
    let q = model.rig().home;
    let trials = 60;
    let mut readings: Vec<Vec<f64>> = Vec::new();
    for _ in 0..trials {
        let v = bench.visit(&q).unwrap();
        readings.push(v.readings().unwrap().to_vec());
    }
    let n = model.n_sensors();
    let mut var = 0.0;
    for i in 0..n {
        let mean = readings.iter().map(|r| r[i]).sum::<f64>() / trials as f64;
        var += readings.iter().map(|r| (r[i] - mean).powi(2)).sum::<f64>() / (trials - 1) as f64;
    }
    let sigma = (var / n as f64).sqrt();
    // 0.1 mm repeatability and the counts' rounding: √(σ² + res²/12). The
    // pooled estimate has n·(trials − 1) degrees of freedom, so a relative sd
    // of 1/√(2·dof) (3.8 % here); the window is ±4 sd.
    let res = model.rig().hardware.resolution();
    let expected = (model.rig().hardware.repeatability.powi(2) + res * res / 12.0).sqrt();
    let sd = 1.0 / (2.0 * (n * (trials - 1)) as f64).sqrt();
    println!(
        "scatter at home over {trials} visits: {:.4} mm (expected {:.4} mm)",
        sigma * 1e3,
        expected * 1e3
    );
    assert!(
        (sigma / expected - 1.0).abs() < 4.0 * sd,
        "{sigma:e} m, expected {expected:e} m ± {:.1} %",
        400.0 * sd
    );
}

#[test]
fn zeroing_presets_the_zero_setting_error() {
    let model = model("portal", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    let cfg = PhysicsConfig::ideal();
    let bench = Bench::new(&model, &truth, &cfg, 5).unwrap();
    let home = bench.home_visit().unwrap();
    assert_eq!(home.readings().unwrap(), truth.zero_error.as_slice());
    assert!(truth.zero_error.iter().all(|e| *e != 0.0));
    // Quantised: the preset is the error to the nearest count.
    let bench = Bench::new(&model, &truth, &PhysicsConfig::default(), 5).unwrap();
    let res = model.rig().hardware.resolution();
    for (r, e) in bench
        .home_visit()
        .unwrap()
        .readings()
        .unwrap()
        .iter()
        .zip(&truth.zero_error)
    {
        assert!((r - e).abs() <= 0.5 * res + 1e-15, "{r} vs {e}");
    }
}

#[test]
fn samples_come_at_the_rate_through_move_and_dwell() {
    let model = model("portal", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    let mut bench = Bench::new(&model, &truth, &PhysicsConfig::default(), 5).unwrap();
    let q = poses(&model, 1, 4)[0];
    let mut samples = Vec::new();
    let v = bench
        .visit_sampled(&q, &mut |s| samples.push(s.clone()))
        .unwrap();
    assert!(v.move_steps > 100);
    let moving = samples.iter().filter(|s| s.phase == Phase::Move).count();
    let expect = (v.dwell_start - samples[0].t) * 100.0;
    assert!(
        (moving as f64 - expect).abs() <= 1.5,
        "{moving} vs {expect}"
    );
    for w in samples.windows(2) {
        assert!((w[1].t - w[0].t - 0.01).abs() < 1e-9);
        assert!(!(w[0].phase == Phase::Dwell && w[1].phase == Phase::Move));
    }
    let last = samples.last().unwrap();
    assert!(last.t <= v.dwell_end + 1e-12);
    assert!(
        samples
            .iter()
            .all(|s| s.counts.len() == 6 && s.visit == v.index)
    );
    // The encoders report the command: the trajectory ends at the pose.
    assert_eq!(last.q_encoder, q);
    // Along the move the readings change with the wires.
    let first = &samples[0];
    assert!(
        first
            .readings
            .iter()
            .zip(&last.readings)
            .any(|(a, b)| (a - b).abs() > 1e-3)
    );
}

#[test]
fn infeasible_poses_are_reported_with_their_reason() {
    let model = model("portal", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    let mut bench = Bench::new(&model, &truth, &PhysicsConfig::ideal(), 5).unwrap();
    // Outside the joint range: refused, not moved.
    let mut q = model.rig().home;
    q[1] = 1.5;
    let v = bench.visit(&q).unwrap();
    match &v.outcome {
        Outcome::Infeasible(r) => {
            assert!(
                matches!(r[0], Infeasible::JointRange { joint: 1, .. }),
                "{r:?}"
            );
            assert!(r[0].to_string().contains("joint 2"), "{}", r[0]);
        }
        o => panic!("expected infeasible, got {o:?}"),
    }
    assert_eq!(v.move_steps, 0);
    // Turned away from the portal: the wires would have to reach behind the robot.
    let away = [2.3, 0.0, 0.0, 0.0, 0.0, 0.0];
    let v = bench.visit(&away.into()).unwrap();
    let Outcome::Infeasible(r) = &v.outcome else {
        panic!("expected infeasible, got {:?}", v.outcome);
    };
    let text: Vec<String> = r.iter().map(|x| x.to_string()).collect();
    println!("turned away:\n  {}", text.join("\n  "));
    assert!(
        r.iter().any(|x| matches!(x, Infeasible::WireRange { .. })),
        "{text:?}"
    );
    // Folded elbow: link 2 meets link 4.
    let folded = [0.0, 0.0, -1.1, 0.0, 0.0, 0.0];
    let v = bench.visit(&folded.into()).unwrap();
    let Outcome::Infeasible(r) = &v.outcome else {
        panic!("expected infeasible, got {:?}", v.outcome);
    };
    assert!(
        r.iter().any(|x| matches!(x, Infeasible::Collision { .. })),
        "{r:?}"
    );
    // A narrow guide: the workspace's corner is past it.
    let narrow = model_with(
        "portal",
        SensorHardware {
            guide_limit_deg: 10.0,
            ..SensorHardware::default()
        },
    );
    let mut bench = Bench::new(&narrow, &truth, &PhysicsConfig::ideal(), 5).unwrap();
    let corner = Pose::from_fn(6, |j| narrow.rig().workspace[j].1);
    let v = bench.visit(&corner).unwrap();
    let Outcome::Infeasible(r) = &v.outcome else {
        panic!("expected infeasible, got {:?}", v.outcome);
    };
    assert!(
        r.iter().any(|x| matches!(x, Infeasible::GuideAngle { .. })),
        "{r:?}"
    );
    // A short wire range, a block in a wire's way, a block at the gripper:
    // the home pose cannot be measured, and the bench says why.
    let home_wire = bench.home_visit().unwrap().truth.wires[0];
    let mid = (home_wire.exit + home_wire.end) * 0.5;
    let gripper = bench.home_visit().unwrap().truth.tool.p;
    let block = |c: nalgebra::Vector3<f64>| Shape::Cuboid {
        center: c.into(),
        half_extents: [0.03; 3],
    };
    type Edit = Box<dyn Fn(&mut Rig)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|r: &mut Rig| r.sensors.iter_mut().for_each(|s| s.range.1 = 1.0)),
            "outside its range",
        ),
        (
            Box::new(move |r: &mut Rig| r.structure.push(block(mid))),
            "wire S1 touches support structure shape 4",
        ),
        (
            Box::new(move |r: &mut Rig| r.structure.push(block(gripper))),
            "link 6 intersects support structure shape 4",
        ),
    ];
    for (edit, why) in cases {
        let mut rig = model.rig().clone();
        edit(&mut rig);
        let m = Model::new(model.robot().clone(), rig);
        let t = Truth::draw(&m, &Perturbation::DEFAULT, 1);
        let err = Bench::new(&m, &t, &PhysicsConfig::ideal(), 5)
            .err()
            .expect("the home pose is infeasible");
        assert!(
            err.message().contains("home pose") && err.message().contains(why),
            "{err}"
        );
        assert_eq!(err.kind(), ErrorKind::Infeasible);
    }
}

#[test]
fn wires_that_cross_a_link_are_caught() {
    let model = model("isotropic", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    let mut bench = Bench::new(&model, &truth, &PhysicsConfig::ideal(), 5).unwrap();
    let hit = poses(&model, 200, 6).iter().find_map(|q| {
        let v = bench.visit(q).unwrap();
        match v.outcome {
            Outcome::Infeasible(r) => r.into_iter().find(|x| {
                matches!(
                    x,
                    Infeasible::WireContact {
                        what: Owner::Link(_),
                        ..
                    }
                )
            }),
            Outcome::Measured(_) => None,
        }
    });
    let hit = hit.expect("no wire met a link in 200 poses");
    println!("{hit}");
}

fn parse(extra: &str) -> wirecal::Result<Rig> {
    let text = wirecal::model::BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == "portal")
        .unwrap()
        .1;
    let cut = text.find("[sensor_hardware]").unwrap();
    Rig::parse(&Source {
        path: PathBuf::from("my-rig.toml"),
        text: format!("{}{extra}", &text[..cut]),
    })
}

#[test]
fn the_hardware_section_is_optional_and_validated() {
    assert_eq!(parse("").unwrap().hardware, SensorHardware::default());
    assert_eq!(
        Rig::load("portal").unwrap().hardware,
        SensorHardware::default()
    );
    assert_eq!(
        Rig::load("isotropic").unwrap().hardware,
        SensorHardware::default()
    );
    let r = parse("[sensor_hardware]\nrepeatability = 5e-5\n").unwrap();
    assert_eq!(r.hardware.repeatability, 5e-5);
    assert_eq!(
        r.hardware.drum_radius,
        SensorHardware::default().drum_radius
    );
    for (extra, place) in [
        (
            "[sensor_hardware]\ndrum_radius = nan\n",
            "sensor_hardware.drum_radius",
        ),
        (
            "[sensor_hardware]\nwire_ea = -1.0\n",
            "sensor_hardware.wire_ea",
        ),
        (
            "[sensor_hardware]\nguide_limit_deg = 95.0\n",
            "sensor_hardware.guide_limit_deg",
        ),
        (
            "[sensor_hardware]\nrepeatability = inf\n",
            "sensor_hardware.repeatability",
        ),
        (
            "[sensor_hardware]\ncounts_per_rev = 0\n",
            "sensor_hardware.counts_per_rev",
        ),
    ] {
        let e = parse(extra).unwrap_err();
        assert_eq!(e.file(), Some(Path::new("my-rig.toml")));
        assert_eq!(e.kind(), ErrorKind::Input);
        // The place is the key, then its line and column in the file.
        let got = e.place().unwrap_or_default();
        assert!(got.starts_with(&format!("{place} (line ")), "{e}");
    }
    let e = parse("[sensor_hardware]\ndrum_radios = 0.02\n").unwrap_err();
    assert!(e.message().contains("drum_radios"), "{e}");
    assert!(e.place().unwrap().starts_with("line "));
    // The TOML error is underneath, its text in the message, not the source.
    assert!(std::error::Error::source(&e).is_none());
    let under = e.underlying().expect("the TOML error");
    assert!(under.is::<toml::de::Error>(), "{under:?}");
}

#[test]
fn bad_physics_settings_are_rejected_by_name() {
    let model = model("portal", None);
    let truth = Truth::draw(&model, &Perturbation::DEFAULT, 1);
    for (cfg, key) in [
        (
            PhysicsConfig {
                dt: 0.0,
                ..PhysicsConfig::default()
            },
            "physics.dt",
        ),
        (
            PhysicsConfig {
                sample_rate: 300.0,
                ..PhysicsConfig::default()
            },
            "physics.sample_rate",
        ),
        (
            PhysicsConfig {
                stiffness: vec![5e4, 5e4, f64::NAN, 5e4, 5e4, 5e4],
                ..PhysicsConfig::default()
            },
            "physics.stiffness[2]",
        ),
    ] {
        let e = Bench::new(&model, &truth, &cfg, 1).err().unwrap();
        assert!(e.message().starts_with(key), "{e}");
    }
    // A budget too small to settle in fails with a clear message.
    let cfg = PhysicsConfig {
        max_settle_steps: 3,
        ..PhysicsConfig::default()
    };
    let e = Bench::new(&model, &truth, &cfg, 1).err().unwrap();
    assert!(e.message().contains("did not settle within 3 steps"), "{e}");
    assert_eq!(e.kind(), ErrorKind::Infeasible);
}

#[test]
fn physics_settings_read_from_toml_with_defaults() {
    let cfg: PhysicsConfig = toml::from_str(
        "dt = 5e-4\nstiffness = [1e4, 1e4, 1e4, 2e4, 2e4, 2e4]\ndrive = \"spring\"\n",
    )
    .unwrap();
    assert_eq!(cfg.dt, 5e-4);
    assert_eq!(cfg.stiffness[3], 2e4);
    assert_eq!(cfg.sample_rate, PhysicsConfig::default().sample_rate);
    cfg.validate().unwrap();
    let e = toml::from_str::<PhysicsConfig>("dt = 5e-4\nstifness = 1.0\n").unwrap_err();
    assert!(e.to_string().contains("stifness"), "{e}");
    let e = toml::from_str::<PhysicsConfig>("drive = \"hydraulic\"\n").unwrap_err();
    assert!(e.to_string().contains("hydraulic"), "{e}");
}
