//! Feasibility along the moves (`physics.check_moves`): a wire that sweeps
//! through a link on the way to a pose whose ends are both clear. The
//! crossing time and depth are computed here from the minimum-jerk closed
//! form, the nominal kinematics and a point–segment distance, not by parry.

use crate::fixtures::{self, segment_distance};
use nalgebra::Vector3;
use wirecal::bench::Owner;
use wirecal::bench::{Bench, Infeasible, Outcome, PhysicsConfig, Sample};
use wirecal::design::plan::NominalRig;
use wirecal::design::plan::order::visit_order;
use wirecal::kinematics;
use wirecal::model::Model;
use wirecal::model::Rig;
use wirecal::model::Shape;
use wirecal::model::poses::Pose;
use wirecal::truth::Truth;

/// The ball's radius, m.
const RADIUS: f64 = 0.012;
/// The shoulder's turn in the move's end pose (the move starts at home, all
/// zero), rad.
const TURN: f64 = 0.3;

fn end_pose() -> Pose {
    Pose::from([0.0, TURN, 0.0, 0.0, 0.0, 0.0])
}

fn nominal_truth(m: &Model) -> Truth {
    let n = m.n_sensors();
    Truth {
        params: m.nominal_params(),
        zero_error: vec![0.0; n],
        nonlinearity_sign: vec![1.0; n],
        encoder_phase: vec![0.0; n],
        gain: vec![0.0; n],
    }
}

/// Sensor S1's wire at commanded `q` on the nominal model: nozzle, end.
fn wire(m: &Model, q: &Pose) -> (Vector3<f64>, Vector3<f64>) {
    let x = m.nominal_params();
    let exit = m.rig().ground[m.rig().sensors[0].ground].xyz;
    let end = kinematics::tool_frame(m, &x, q).point(&kinematics::wire_end(m, &x, 0));
    (exit, end)
}

/// The isotropic rig on a DOGHI whose first link carries a ball (a bracket)
/// where S1's wire runs, 70 % of the way from its nozzle, at half the
/// shoulder's turn, and the ball's centre (world). The first joint never
/// turns here, so the ball stays put while the shoulder swings the wire
/// across it; at both ends of the move the wire passes ~40 mm from it.
fn rig_with_ball() -> (Model, Vector3<f64>) {
    let plain = Model::new(fixtures::robot(), Rig::load("isotropic").unwrap());
    let mid = Pose::from_fn(6, |j| end_pose()[j] / 2.0);
    let (exit, end) = wire(&plain, &mid);
    let centre = exit + (end - exit) * 0.7;
    let f0 = kinematics::link_frames(&plain, &plain.nominal_params(), &mid)[0];
    let local = f0.r.transpose() * (centre - f0.p);
    let mut robot = fixtures::robot();
    robot.joints[0].link.shapes.push(Shape::Sphere {
        center: [local.x, local.y, local.z],
        radius: RADIUS,
    });
    (Model::new(robot, plain.rig().clone()), centre)
}

/// The bench's minimum-jerk command at `t`, written out from its closed form.
fn command(from: &Pose, to: &Pose, physics: &PhysicsConfig, t: f64) -> (Pose, f64) {
    let span = (0..6).map(|j| (to[j] - from[j]).abs()).fold(0.0, f64::max);
    let duration = (1.875 * span / physics.max_joint_speed)
        .max((10.0 / 3f64.sqrt() * span / physics.max_joint_accel).sqrt());
    let tau = (t / duration).clamp(0.0, 1.0);
    let s = 10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5);
    (
        Pose::from_fn(6, |j| from[j] + (to[j] - from[j]) * s),
        duration,
    )
}

/// Distance of S1's wire from the ball's centre at `t` into the move from home.
fn distance(m: &Model, centre: &Vector3<f64>, physics: &PhysicsConfig, t: f64) -> f64 {
    let (q, _) = command(&m.rig().home, &end_pose(), physics, t);
    let (exit, end) = wire(m, &q);
    segment_distance(centre, centre, &exit, &end)
}

fn on_the_way(outcome: &Outcome) -> Vec<Infeasible> {
    match outcome {
        Outcome::Infeasible(r) => r
            .iter()
            .filter(|r| matches!(r, Infeasible::OnTheWay { .. }))
            .cloned()
            .collect(),
        Outcome::Measured(_) => Vec::new(),
    }
}

#[test]
fn a_wire_swept_through_a_link_refuses_the_pose_at_the_crossing_time() {
    let (m, centre) = rig_with_ball();
    let physics = PhysicsConfig {
        check_moves: true,
        ..PhysicsConfig::ideal()
    };
    let (_, duration) = command(&m.rig().home, &end_pose(), &physics, 0.0);
    // Both ends clear of the ball, the middle through its centre.
    assert!(distance(&m, &centre, &physics, 0.0) > 2.0 * RADIUS);
    assert!(distance(&m, &centre, &physics, duration) > 2.0 * RADIUS);
    assert!(distance(&m, &centre, &physics, duration / 2.0) < 1e-9);
    // The first instant S1's wire meets the ball, by bisection.
    let (mut lo, mut hi) = (0.0, duration / 2.0);
    for _ in 0..60 {
        let t = 0.5 * (lo + hi);
        if distance(&m, &centre, &physics, t) < RADIUS {
            hi = t;
        } else {
            lo = t;
        }
    }
    let crossing = hi;

    let truth = nominal_truth(&m);
    let mut bench = Bench::new(&m, &truth, &physics, 1).unwrap();
    let start = bench.home_visit().unwrap().dwell_end;
    let mut samples: Vec<Sample> = Vec::new();
    let v = bench
        .visit_sampled(&end_pose(), &mut |s| samples.push(s.clone()))
        .unwrap();
    assert!(v.readings().is_none(), "measured: {:?}", v.outcome);
    let Outcome::Infeasible(all) = &v.outcome else {
        unreachable!()
    };
    let [Infeasible::OnTheWay { clash, depth, time }] = &all[..] else {
        panic!("expected one clash on the way, found {all:?}");
    };
    let touch = Infeasible::WireContact {
        sensor: "S1".into(),
        what: Owner::Link(0),
    };
    assert_eq!(**clash, touch);
    // The first recorded sample at or after the crossing.
    let period = 1.0 / physics.sample_rate;
    assert!(
        *time >= crossing - 1e-9 && *time < crossing + period + 1e-9,
        "reported {time} s into the move, the wire meets the ball at {crossing} s"
    );
    let sampled: Vec<f64> = samples
        .iter()
        .filter(|s| s.phase == wirecal::bench::Phase::Move)
        .map(|s| s.t - start)
        .collect();
    assert!(
        sampled.iter().any(|t| (t - time).abs() < 1e-9),
        "{time} s is not a recorded sample's time"
    );
    // The deepest sample: parry's penetration of a segment into a ball is
    // the radius less the centre's distance from the segment.
    let deepest = sampled
        .iter()
        .map(|&t| RADIUS - distance(&m, &centre, &physics, t))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (depth - deepest).abs() < 1e-6,
        "depth {depth} m, computed {deepest} m"
    );
    let said = all[0].to_string();
    assert_eq!(
        said,
        format!(
            "on the way here, from {time:.2} s into the move: wire S1 touches link 1, {:.2} mm deep at worst",
            depth * 1e3
        )
    );
    assert_eq!(v.outcome.wire_trouble("S1"), Some(said));

    // With the check off the same pose is measured, everything else equal.
    let off = PhysicsConfig {
        check_moves: false,
        ..physics.clone()
    };
    let mut bench = Bench::new(&m, &truth, &off, 1).unwrap();
    let w = bench.visit(&end_pose()).unwrap();
    assert!(w.readings().is_some(), "{:?}", w.outcome);
    assert_eq!(
        (w.move_steps, w.settle_steps),
        (v.move_steps, v.settle_steps)
    );
    assert_eq!(w.truth, v.truth);

    // The planner refuses the approach, at one of its instants after the
    // crossing, and judges both ends clear.
    let rig = NominalRig::new(&m, &physics).unwrap();
    assert!(rig.check(&m.rig().home).is_empty());
    assert!(rig.check(&end_pose()).is_empty());
    let refused = rig.check_move(&m.rig().home, &end_pose());
    let [Infeasible::OnTheWay { clash, time, .. }] = &refused[..] else {
        panic!("the planner found {refused:?}");
    };
    assert_eq!(**clash, touch);
    let step =
        duration / (wirecal::design::plan::move_points(&m.rig().home, &end_pose()) + 1) as f64;
    assert!(
        *time >= crossing && *time < crossing + step + 1e-9,
        "{time} s"
    );
    assert!(
        NominalRig::new(&m, &off)
            .unwrap()
            .check_move(&m.rig().home, &end_pose())
            .is_empty()
    );
}

/// The planner visits a pose whose approach from home clashes after one
/// that gives it a clear approach, and counts no clashing move.
#[test]
fn the_planner_defers_a_pose_whose_approach_clashes() {
    let (m, _) = rig_with_ball();
    let physics = PhysicsConfig {
        check_moves: true,
        ..PhysicsConfig::ideal()
    };
    let rig = NominalRig::new(&m, &physics).unwrap();
    let home = m.rig().home;
    let target = end_pose();
    assert!(!rig.check_move(&home, &target).is_empty());
    // A detour pose whose moves from home and to the target are clear.
    let mut detours = Vec::new();
    for a in [0.0, 0.2, -0.2] {
        for b in [0.0, TURN] {
            for c in [0.2, -0.2, 0.4, -0.4] {
                detours.push(Pose::from([a, b, c, 0.0, 0.0, 0.0]));
            }
        }
    }
    let via = detours
        .into_iter()
        .find(|q| {
            rig.check(q).is_empty()
                && rig.check_move(&home, q).is_empty()
                && rig.check_move(q, &target).is_empty()
        })
        .expect("a detour with clear moves");
    let (order, stats) = visit_order(&rig, &home, &[target, via]);
    assert_eq!(order, vec![1, 0]);
    assert_eq!((stats.moves, stats.deferred, stats.clashing), (2, 1, 0));
    // Without the detour the clash is unavoidable, and counted.
    let (order, stats) = visit_order(&rig, &home, &[target]);
    assert_eq!(order, vec![0]);
    assert_eq!((stats.deferred, stats.clashing), (0, 1));
}

/// `physics.check_moves = false` gives today's results: on the default
/// (noisy, compliant) bench, the two runs' visits are equal but for the
/// clashes on the way, which only the checked run reports.
#[test]
fn the_check_changes_nothing_but_the_refusals() {
    let m = fixtures::model("isotropic", None);
    let truth = Truth::draw(&m, &wirecal::truth::Perturbation::DEFAULT, 3);
    let set = wirecal::model::poses::uniform(&m.rig().workspace, 12, 5);
    let run = |check_moves: bool| {
        let cfg = PhysicsConfig {
            check_moves,
            ..PhysicsConfig::default()
        };
        Bench::new(&m, &truth, &cfg, 9)
            .unwrap()
            .visit_all(&set)
            .unwrap()
    };
    let (on, off) = (run(true), run(false));
    for (a, b) in on.iter().zip(&off) {
        assert_eq!(
            (a.q, a.move_steps, a.settle_steps, &a.truth),
            (b.q, b.move_steps, b.settle_steps, &b.truth)
        );
        let moved = on_the_way(&a.outcome);
        assert!(on_the_way(&b.outcome).is_empty());
        if moved.is_empty() {
            assert_eq!(a.outcome, b.outcome, "visit {}", a.index);
        } else if let Outcome::Infeasible(r) = &a.outcome {
            let settled: Vec<_> = r
                .iter()
                .filter(|r| !matches!(r, Infeasible::OnTheWay { .. }))
                .cloned()
                .collect();
            match &b.outcome {
                Outcome::Infeasible(s) => assert_eq!(&settled, s),
                Outcome::Measured(_) => assert!(settled.is_empty()),
            }
        }
    }
}

/// The radius of the ball on the base, m: as thick as the gripper's capsule,
/// the thinnest body the planner's instants are spaced for.
const BALL: f64 = 0.025;

/// The isotropic rig with a ball on the base where S1's wire runs (70 % of
/// the way from its nozzle) at [`MIDWAY`], and the ball's centre.
fn rig_with_ball_midway() -> (Model, Vector3<f64>) {
    let plain = Model::new(fixtures::robot(), Rig::load("isotropic").unwrap());
    let (exit, end) = wire(&plain, &MIDWAY);
    let centre = exit + (end - exit) * 0.7;
    let mut robot = fixtures::robot();
    robot.base_shapes.push(Shape::Sphere {
        center: [centre.x, centre.y, centre.z],
        radius: BALL,
    });
    (Model::new(robot, plain.rig().clone()), centre)
}

/// The waist's and the shoulder's turn in [`FIRST`] and [`SECOND`], rad.
const SWING: f64 = 0.5;
/// Two poses, one with the waist turned, one with the shoulder, and the
/// pose halfway along the straight joint path between them (the
/// minimum-jerk path's pose at half its time).
const FIRST: Pose = Pose::from_array([-SWING, 0.0, 0.0, 0.0, 0.0, 0.0]);
const SECOND: Pose = Pose::from_array([0.0, SWING, 0.0, 0.0, 0.0, 0.0]);
const MIDWAY: Pose = Pose::from_array([-SWING / 2.0, SWING / 2.0, 0.0, 0.0, 0.0, 0.0]);
/// A pose whose path from home passes [`MIDWAY`].
const BEYOND: Pose = Pose::from_array([-SWING, SWING, 0.0, 0.0, 0.0, 0.0]);

/// Least distance of S1's wire from `centre` along the bench's move from
/// `from` to `to`, at 400 instants of its closed form.
fn closest(m: &Model, centre: &Vector3<f64>, from: &Pose, to: &Pose) -> f64 {
    let physics = PhysicsConfig::ideal();
    let (_, duration) = command(from, to, &physics, 0.0);
    (0..=400)
        .map(|k| {
            let (q, _) = command(from, to, &physics, duration * k as f64 / 400.0);
            let (exit, end) = wire(m, &q);
            segment_distance(centre, centre, &exit, &end)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The planned route: the move between two poses sweeps S1's wire through
/// a ball on the base, so the route goes through home, whose paths to both
/// are clear; a pose whose path from home meets the ball is refused before
/// the run. The bench then drives the route clear, and the direct move it
/// avoided is refused on the way.
#[test]
fn the_planned_route_detours_through_home_and_the_bench_finds_it_clear() {
    use wirecal::design::plan::route::{self, Step};
    let (m, centre) = rig_with_ball_midway();
    let home = m.rig().home;
    // The geometry, from the closed form: only the direct move and the
    // path home → BEYOND meet the ball.
    assert!(closest(&m, &centre, &home, &FIRST) > 1.5 * BALL);
    assert!(closest(&m, &centre, &home, &SECOND) > 1.5 * BALL);
    assert!(closest(&m, &centre, &FIRST, &SECOND) < 1e-3);
    assert!(closest(&m, &centre, &home, &BEYOND) < 1e-3);
    let (exit, end) = wire(&m, &BEYOND);
    assert!(segment_distance(&centre, &centre, &exit, &end) > 1.5 * BALL);

    let physics = PhysicsConfig {
        check_moves: true,
        ..PhysicsConfig::ideal()
    };
    let rig = NominalRig::new(&m, &physics).unwrap();
    let planned = route::plan(&rig, &home, &home, &[FIRST, SECOND, BEYOND], None);
    let Step::Refuse { pose: 2, reasons } = &planned.steps[0] else {
        panic!("{:?}", planned.steps);
    };
    let touch = Infeasible::WireContact {
        sensor: "S1".into(),
        what: Owner::Base,
    };
    // Among its reasons (the path also passes S1 through another wire), the ball.
    assert!(
        reasons.iter().any(|r| matches!(r,
            Infeasible::Unreachable { clash } if matches!(&**clash,
                Infeasible::OnTheWay { clash, .. } if **clash == touch))),
        "{reasons:?}"
    );
    assert_eq!(
        planned.steps[1..],
        [
            Step::Drive {
                pose: 0,
                via: Vec::new(),
                detour: false
            },
            Step::Drive {
                pose: 1,
                via: vec![home],
                detour: true
            }
        ]
    );
    assert_eq!(
        (planned.detours(), planned.reordered(), planned.refused()),
        (1, 0, 1)
    );

    // The bench drives the route and its own check finds it clear.
    let truth = nominal_truth(&m);
    let mut bench = Bench::new(&m, &truth, &physics, 1).unwrap();
    let refused = bench.refuse(&BEYOND, reasons.clone());
    assert!(
        refused
            .outcome
            .wire_trouble("S1")
            .is_some_and(|w| w.starts_with("refused before the run")),
        "{:?}",
        refused.outcome
    );
    assert_eq!(refused.move_steps, 0);
    let mut samples: Vec<Sample> = Vec::new();
    let a = bench
        .visit_through(&[], &FIRST, &mut |s| samples.push(s.clone()))
        .unwrap();
    let b = bench
        .visit_through(&[home], &SECOND, &mut |s| samples.push(s.clone()))
        .unwrap();
    assert!(a.readings().is_some(), "{:?}", a.outcome);
    assert!(b.readings().is_some(), "{:?}", b.outcome);
    // The detour is one move: its samples come before the dwell, home among them.
    let moved: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.visit == b.index && s.phase == wirecal::bench::Phase::Move)
        .collect();
    assert!(moved.iter().all(|s| s.t <= b.dwell_start + 1e-12));
    // At rest at home within a sample period of the first leg's end (the
    // minimum-jerk profile is within ~1e-5 rad of its end there).
    let nearest = moved
        .iter()
        .map(|s| {
            (0..6)
                .map(|j| (s.q_encoder[j] - home[j]).abs())
                .fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min);
    assert!(nearest < 1e-4, "the detour came {nearest} rad from home");
    let (_, out) = command(&FIRST, &home, &physics, 0.0);
    let (_, back) = command(&home, &SECOND, &physics, 0.0);
    let dt = physics.dt;
    assert_eq!(
        b.move_steps,
        (out / dt).ceil() as usize + (back / dt).ceil() as usize
    );

    // The direct move it avoided is refused on the way, on the truth too.
    let mut direct = Bench::new(&m, &truth, &physics, 1).unwrap();
    direct.visit(&FIRST).unwrap();
    let v = direct.visit(&SECOND).unwrap();
    let seen = on_the_way(&v.outcome);
    assert!(
        seen.iter()
            .any(|r| matches!(r, Infeasible::OnTheWay { clash, .. } if **clash == touch)),
        "{:?}",
        v.outcome
    );
}

/// With `physics.check_moves = false`, both routes are the bench of before
/// the route: the scenario's poses in draw order, each by
/// [`Bench::visit_sampled`] from the last, sample for sample and visit for
/// visit; with the check on, the planned route differs from the drawn one.
#[test]
fn with_the_check_off_either_route_is_the_draw_order() {
    use wirecal::seeds::Seeds;
    use wirecal::study::{pipeline, scenario};
    let sim = |overrides: &[&str]| {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        let loaded = scenario::load(None, &o, None).unwrap();
        let s = &loaded.scenario;
        let model = pipeline::model(&loaded, &s.rig).unwrap();
        let mut samples = Vec::new();
        let sim = pipeline::simulate(s, model, s.seed, &mut |x| samples.push(x.clone())).unwrap();
        (loaded, sim, samples)
    };
    let base = [
        "poses.count=8",
        "physics.check_moves=false",
        "identification.splits=[8]",
    ];
    let (loaded, planned, planned_samples) = sim(&base);
    let (_, drawn, drawn_samples) = sim(&[base[0], base[1], base[2], "poses.route=\"draw\""]);
    // Before the route: the bench over the drawn poses, in order.
    let s = &loaded.scenario;
    let model = pipeline::model(&loaded, &s.rig).unwrap();
    let seeds = Seeds::from_master(s.seed);
    let poses = pipeline::pose_set(s, &model, seeds.poses).unwrap();
    let truth = Truth::draw(&model, &s.truth.perturbation(), seeds.truth);
    let mut bench = Bench::new(&model, &truth, &s.physics, seeds.bench).unwrap();
    let mut samples = Vec::new();
    let visits: Vec<_> = poses
        .iter()
        .map(|q| {
            bench
                .visit_sampled(q, &mut |x| samples.push(x.clone()))
                .unwrap()
        })
        .collect();
    assert_eq!(planned.visits, visits);
    assert_eq!(drawn.visits, visits);
    assert_eq!(planned_samples, samples);
    assert_eq!(drawn_samples, samples);

    // With the check on the draw itself differs: the default scenario's
    // first eight include some no straight path from home reaches
    // untangled, which the reachable draw skips.
    let (_, on, _) = sim(&[base[0], base[2], "physics.check_moves=true"]);
    let order: Vec<_> = on.visits.iter().map(|v| v.q).collect();
    assert_ne!(order, poses);
}
