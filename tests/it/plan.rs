//! Pose-grid planning: the planner's physics-free feasibility agrees with the
//! bench, the exchange beats random and greedy grids on the rig, and grid
//! files reach scenarios.

use crate::fixtures::{model, scratch};
use wirecal::bench::{Bench, Infeasible, Outcome, PhysicsConfig};
use wirecal::design::plan::{self, NominalRig, Objective};
use wirecal::model::poses;
use wirecal::truth::Truth;

/// A verdict without its numbers: the settled pose of the bench is the
/// command to ~1e-9 rad, so lengths and distances differ in the last digits.
/// The settled pose's alone: the moves are judged apart (`on_the_way.rs`).
fn verdict(reasons: &[Infeasible]) -> Vec<String> {
    let mut v: Vec<String> = reasons
        .iter()
        .filter(|r| {
            !matches!(
                r,
                Infeasible::OnTheWay { .. } | Infeasible::Unreachable { .. }
            )
        })
        .map(|r| match r {
            Infeasible::JointRange { joint, .. } => format!("range {joint}"),
            Infeasible::WireRange { sensor, .. } => format!("wire range {sensor}"),
            Infeasible::GuideAngle { sensor, .. } => format!("angle {sensor}"),
            Infeasible::WireContact { sensor, what } => format!("contact {sensor} {what}"),
            Infeasible::WiresTooClose { a, b, .. } => format!("close {a} {b}"),
            Infeasible::Collision { a, b } => format!("collision {a} {b}"),
            Infeasible::OutsideAcceptance { reflector, .. } => format!("cone {reflector}"),
            Infeasible::BeamBlocked { reflector, what } => format!("beam {reflector} {what}"),
            Infeasible::TrackerRange { reflector, .. } => format!("tracker range {reflector}"),
            Infeasible::OnTheWay { .. } | Infeasible::Unreachable { .. } => {
                unreachable!("filtered out above")
            }
            other => format!("{other:?}"),
        })
        .collect();
    v.sort();
    v
}

/// An independent judge of a settled bench pose, written here from the
/// documented rules (docs/planning.md, the bench's feasibility) with its own
/// geometry: closed-form point-in-shape and segment–segment distances, wires
/// sampled every 0.25 mm against the shapes. It shares no code with
/// `bench::feasibility::check`.
mod judge {
    use crate::fixtures::segment_distance as segments;
    use nalgebra::Vector3;
    use wirecal::bench::Owner;
    use wirecal::bench::Wire;
    use wirecal::model::Model;
    use wirecal::model::Shape;
    use wirecal::model::frame::Frame;

    /// Sample spacing along a wire or a capsule's axis, m.
    const STEP: f64 = 2.5e-4;
    /// How far past its attachment's surface a wire may start touching it, m.
    const ATTACH: f64 = 1e-4;
    /// Two wires sharing an end are compared this far from it, m.
    const SHARED: f64 = 0.02;

    /// A shape in the world: a swept sphere (segment and radius) or an axis-aligned box.
    #[derive(Clone, Copy)]
    enum Solid {
        Swept(Vector3<f64>, Vector3<f64>, f64),
        Boxed(Frame, Vector3<f64>, Vector3<f64>),
    }

    fn v(a: &[f64; 3]) -> Vector3<f64> {
        Vector3::new(a[0], a[1], a[2])
    }

    fn place(f: &Frame, s: &Shape) -> Solid {
        match s {
            Shape::Capsule { a, b, radius } => {
                Solid::Swept(f.point(&v(a)), f.point(&v(b)), *radius)
            }
            Shape::Sphere { center, radius } => {
                let c = f.point(&v(center));
                Solid::Swept(c, c, *radius)
            }
            Shape::Cuboid {
                center,
                half_extents,
            } => Solid::Boxed(*f, v(center), v(half_extents)),
            other => panic!("the judge knows capsules, spheres and boxes, not {other:?}"),
        }
    }

    /// Distance from `p` to the segment `a b`.
    fn to_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        segments(p, p, a, b)
    }

    /// Distance from `p` to a box (0 inside).
    fn to_box(f: &Frame, c: &Vector3<f64>, h: &Vector3<f64>, p: &Vector3<f64>) -> f64 {
        let local = f.r.transpose() * (p - f.p) - c;
        Vector3::from_fn(|i, _| (local[i].abs() - h[i]).max(0.0)).norm()
    }

    fn inside(s: &Solid, p: &Vector3<f64>) -> bool {
        match s {
            Solid::Swept(a, b, r) => to_segment(p, a, b) < *r,
            Solid::Boxed(f, c, h) => to_box(f, c, h, p) == 0.0,
        }
    }

    /// Points every `STEP` from `from` to `to`, both ends included.
    fn samples(from: &Vector3<f64>, to: &Vector3<f64>) -> Vec<Vector3<f64>> {
        let n = ((to - from).norm() / STEP).ceil().max(1.0) as usize;
        (0..=n)
            .map(|i| from + (to - from) * (i as f64 / n as f64))
            .collect()
    }

    /// Whether the wire from `attached` to `free` enters `s`; with `trim`,
    /// the run inside `s` from the attachment (plus `ATTACH`) is its own.
    fn wire_enters(s: &Solid, attached: &Vector3<f64>, free: &Vector3<f64>, trim: bool) -> bool {
        let pts = samples(attached, free);
        let mut skip = 0;
        if trim {
            while skip < pts.len() && inside(s, &pts[skip]) {
                skip += 1;
            }
            skip += (ATTACH / STEP).ceil() as usize;
        }
        pts.iter().skip(skip).any(|p| inside(s, p))
    }

    /// Whether two solids intersect.
    fn meet(a: &Solid, b: &Solid) -> bool {
        match (a, b) {
            (Solid::Swept(a0, a1, ra), Solid::Swept(b0, b1, rb)) => {
                segments(a0, a1, b0, b1) < ra + rb
            }
            (Solid::Swept(a0, a1, r), Solid::Boxed(f, c, h))
            | (Solid::Boxed(f, c, h), Solid::Swept(a0, a1, r)) => {
                samples(a0, a1).iter().any(|p| to_box(f, c, h, p) < *r)
            }
            (Solid::Boxed(fa, ca, ha), Solid::Boxed(fb, cb, hb)) => {
                // Both are world-aligned here (base and structure): interval overlap.
                assert!(
                    fa.r == nalgebra::Matrix3::identity() && fb.r == nalgebra::Matrix3::identity()
                );
                let (pa, pb) = (fa.p + ca, fb.p + cb);
                (0..3).all(|i| (pa[i] - pb[i]).abs() < ha[i] + hb[i])
            }
        }
    }

    /// The reasons, as the planner test's `verdict` spells them, why the
    /// bench's settled state (links at `q`, `wires`) cannot be measured.
    pub fn verdict(
        model: &Model,
        q: &[f64],
        wires: &[Wire],
        limits: &[f64],
        clearance: f64,
    ) -> Vec<String> {
        let x = model.nominal_params();
        let frames = wirecal::kinematics::link_frames(model, &x, q);
        let world = Frame {
            r: nalgebra::Matrix3::identity(),
            p: Vector3::zeros(),
        };
        let mut solids: Vec<(Owner, Solid)> = Vec::new();
        for s in &model.robot().base_shapes {
            solids.push((Owner::Base, place(&world, s)));
        }
        for (j, joint) in model.robot().joints.iter().enumerate() {
            for s in &joint.link.shapes {
                solids.push((Owner::Link(j), place(&frames[j], s)));
            }
        }
        for (k, s) in model.rig().structure.iter().enumerate() {
            solids.push((Owner::Structure(k), place(&world, s)));
        }
        let sensors = &model.rig().sensors;
        let mut out = Vec::new();
        for ((s, w), limit) in sensors.iter().zip(wires).zip(limits) {
            if w.length < s.range.0 || w.length > s.range.1 {
                out.push(format!("wire range {}", s.name));
            }
            if w.angle > *limit {
                out.push(format!("angle {}", s.name));
            }
        }
        for (s, w) in sensors.iter().zip(wires) {
            for (owner, solid) in &solids {
                let hit = match owner {
                    Owner::Link(5) => wire_enters(solid, &w.end, &w.exit, true),
                    Owner::Structure(_) => wire_enters(solid, &w.exit, &w.end, true),
                    _ => wire_enters(solid, &w.exit, &w.end, false),
                };
                if hit {
                    out.push(format!("contact {} {owner}", s.name));
                }
            }
        }
        for i in 0..wires.len() {
            for k in i + 1..wires.len() {
                let (a, b) = (&sensors[i], &sensors[k]);
                let (ground, grip) = (a.ground == b.ground, a.gripper == b.gripper);
                let cut = |w: &Wire| {
                    let d = w.end - w.exit;
                    let u = d / d.norm();
                    let t = SHARED.min(0.5 * d.norm());
                    (
                        if ground { w.exit + u * t } else { w.exit },
                        if grip { w.end - u * t } else { w.end },
                    )
                };
                let ((a0, a1), (b0, b1)) = (cut(&wires[i]), cut(&wires[k]));
                let limit = if ground || grip {
                    clearance.min(SHARED)
                } else {
                    clearance
                };
                if segments(&a0, &a1, &b0, &b1) < limit {
                    out.push(format!("close {} {}", a.name, b.name));
                }
            }
        }
        for (n, (oa, sa)) in solids.iter().enumerate() {
            for (ob, sb) in &solids[n + 1..] {
                let checked = match (oa, ob) {
                    (Owner::Link(x), Owner::Link(y)) => x.abs_diff(*y) >= 2,
                    (Owner::Base, Owner::Link(y)) | (Owner::Link(y), Owner::Base) => *y >= 1,
                    (Owner::Structure(_), Owner::Structure(_)) | (Owner::Base, Owner::Base) => {
                        false
                    }
                    _ => true,
                };
                if checked && meet(sa, sb) {
                    out.push(format!("collision {oa} {ob}"));
                }
            }
        }
        out.sort();
        out.dedup();
        out
    }
}

#[test]
fn planner_feasibility_equals_the_ideal_bench_at_nominal_truth() {
    for rig in ["isotropic", "portal"] {
        let model = model(rig, None);
        let n = model.n_sensors();
        let truth = Truth {
            params: model.nominal_params(),
            zero_error: vec![0.0; n],
            nonlinearity_sign: vec![1.0; n],
            encoder_phase: vec![0.0; n],
            gain: vec![0.0; n],
        };
        // The settled pose, the planner's `check` (its moves: on_the_way.rs).
        let physics = PhysicsConfig {
            check_moves: false,
            ..PhysicsConfig::ideal()
        };
        let mut bench = Bench::new(&model, &truth, &physics, 3).unwrap();
        let planner = NominalRig::new(&model, &physics).unwrap();
        // Full ranges reject for every reason; the workspace gives feasible poses.
        let mut set = poses::uniform(&model.robot().ranges(), 60, 11);
        set.extend(poses::uniform(&model.rig().workspace, 30, 12));
        let (mut feasible, mut kinds) = (0, std::collections::BTreeSet::new());
        let mut judging = std::time::Duration::ZERO;
        let limits: Vec<f64> = bench.reels().iter().map(|r| r.guide_limit).collect();
        let ranges = model.robot().ranges();
        for q in &set {
            let v = bench.visit(q).unwrap();
            // The bench's settled state, judged independently; a command
            // outside the ranges is refused before any motion.
            let out_of_range: Vec<String> = (0..6)
                .filter(|&j| q[j] < ranges[j].0 || q[j] > ranges[j].1)
                .map(|j| format!("range {j}"))
                .collect();
            let judged = if out_of_range.is_empty() {
                let t = std::time::Instant::now();
                let j = judge::verdict(
                    &model,
                    &v.truth.q,
                    &v.truth.wires,
                    &limits,
                    physics.wire_clearance,
                );
                judging += t.elapsed();
                j
            } else {
                out_of_range
            };
            assert_eq!(
                matches!(v.outcome, Outcome::Measured(_)),
                judged.is_empty(),
                "{rig}, q = {q:?}: {judged:?}"
            );
            let mine = planner.check(q);
            assert_eq!(verdict(&mine), judged, "{rig}, q = {q:?}");
            feasible += usize::from(mine.is_empty());
            kinds.extend(mine.iter().map(plan::infeasible_kind));
        }
        println!(
            "{rig}: {feasible} of {} feasible; reasons seen: {kinds:?}; judged in {:.2} s",
            set.len(),
            judging.as_secs_f64()
        );
        // Measured: isotropic 42 of 90 feasible, portal 50; every kind of
        // reason but the exit angle seen on the isotropic rig, all on the portal.
        let (expected, angle) = if rig == "isotropic" {
            (42, false)
        } else {
            (50, true)
        };
        assert!(feasible.abs_diff(expected) <= 5, "{rig}: {feasible}");
        let mut want = vec![
            "collision",
            "wire range",
            "wire–link contact",
            "wire–wire clearance",
        ];
        if angle {
            want.push("exit angle");
        }
        want.sort_unstable();
        assert_eq!(kinds.into_iter().collect::<Vec<_>>(), want, "{rig}");
    }
}

#[test]
fn planned_grid_beats_random_and_greedy_grids() {
    let model = model("isotropic", None);
    let physics = PhysicsConfig::default();
    let opts = plan::GridOptions {
        n: 24,
        candidates: 600,
        objective: Objective::O1,
        full_range: false,
        seed: 4,
        random_grids: 10,
        priority: Default::default(),
        rtol: wirecal::identify::RTOL,
    };
    let p = plan::plan(&model, &physics, &opts).unwrap();
    let r = &p.report;
    assert_eq!(p.grid.len(), 24);
    // Measured 211 of 600 (571 at their poses alone: the route's rule from
    // home, the check along the moves being on, rejects most of the rest).
    assert!((190..=230).contains(&r.feasible), "{}", r.feasible);
    assert!(r.optimised.objective >= r.greedy.objective);
    assert!(r.optimised.objective > r.random.indices["objective"].max);
    // The identifier's own O1 (each grid's scaling) agrees.
    assert!(r.optimised.o1 > r.random.indices["o1"].max);
    // Every pose of the grid passes the planner's check; same seed, same report.
    let rig = NominalRig::new(&model, &physics).unwrap();
    assert!(p.grid.iter().all(|q| rig.check(q).is_empty()));
    let again = plan::plan(&model, &physics, &opts).unwrap();
    assert_eq!(p.grid, again.grid);
    assert_eq!(
        serde_json::to_string(r).unwrap(),
        serde_json::to_string(&again.report).unwrap()
    );
}

#[test]
fn eigenvalue_objectives_beat_random_grids_on_the_rig() {
    let model = model("isotropic", None);
    for objective in [Objective::O3, Objective::O4, Objective::O5] {
        let opts = plan::GridOptions {
            n: 20,
            candidates: 400,
            objective,
            full_range: false,
            seed: 2,
            random_grids: 8,
            priority: Default::default(),
            rtol: wirecal::identify::RTOL,
        };
        let r = plan::plan(&model, &PhysicsConfig::default(), &opts)
            .unwrap()
            .report;
        assert!(r.optimised.objective >= r.greedy.objective, "{objective:?}");
        assert!(
            r.optimised.objective > r.random.indices["objective"].max,
            "{objective:?}"
        );
    }
}

#[test]
fn scenarios_visit_a_grid_file_then_control_poses() {
    let dir = scratch("plan");
    let grid = [
        [0.1, -0.2, 0.3, 0.4, -0.5, 0.6],
        [0.0, 0.1, 0.2, 0.0, 0.3, 0.0],
    ]
    .map(wirecal::model::poses::Pose::from);
    std::fs::write(dir.join("grid.toml"), plan::grid::render(&[], &grid, &[])).unwrap();
    std::fs::write(
        dir.join("s.toml"),
        "name = \"g\"\n[poses]\nfile = \"grid.toml\"\ncontrol = 3\n[identification]\nsplits = [2]\n",
    )
    .unwrap();
    let loaded = wirecal::study::scenario::load(Some(&dir.join("s.toml")), &[], None).unwrap();
    let model = wirecal::study::pipeline::model(&loaded, &loaded.scenario.rig).unwrap();
    let poses = wirecal::study::pipeline::pose_set(&loaded.scenario, &model, 7).unwrap();
    assert_eq!(poses.len(), 5);
    for (a, b) in poses.iter().zip(&grid) {
        for j in 0..6 {
            assert!((a[j] - b[j]).abs() < 1e-15);
        }
    }
    // A bad entry is reported with the grid file and its line.
    std::fs::write(
        dir.join("grid.toml"),
        "[[pose]]\nq_deg = [0, 0, 0, 0, 0, 0]\n[[pose]]\nq_deg = [0, 0]\n",
    )
    .unwrap();
    let e = wirecal::study::scenario::load(Some(&dir.join("s.toml")), &[], None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("grid.toml") && e.contains("pose[1].q_deg") && e.contains("line 4"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_predicted_objective_is_the_prediction_of_the_chosen_grid() {
    use wirecal::design::predict::{self, NoiseBudget};
    let model = model("isotropic", None);
    let physics = PhysicsConfig::default();
    let control = poses::uniform(&model.rig().workspace, 12, 5);
    let mut opts = plan::GridOptions {
        n: 20,
        candidates: 400,
        objective: Objective::Predicted,
        full_range: false,
        seed: 3,
        random_grids: 6,
        priority: Default::default(),
        rtol: wirecal::identify::RTOL,
    };
    let p = plan::plan_with_control(&model, &physics, &opts, &control).unwrap();
    let r = &p.report;
    assert_eq!(p.grid.len(), 20);
    // The independent computation: `predict` on the final grid, with the
    // subset it chooses itself on the grid's poses (the same count; which
    // ground coordinates hold the gauge may differ, and the aligned error
    // does not depend on it).
    let budget = NoiseBudget::from_bench(&model.rig().hardware, &physics, 0.0);
    // The planner predicts the structural subset: nothing held as weak (a
    // stated reading σ of 0), as its objective has it.
    let settings = wirecal::identify::Settings {
        priority: opts.priority.clone(),
        rtol: opts.rtol,
        noise_sigma: Some(0.0),
        ..Default::default()
    };
    let e_spos = |grid: &[wirecal::model::poses::Pose]| {
        let pred = predict::predict(&model, grid, &control, &budget, &settings).unwrap();
        assert_eq!(pred.subset().len(), r.subset.len());
        pred.control().unwrap().e_spos
    };
    let e = e_spos(&p.grid);
    let rel = (r.optimised.objective.powi(2) - e * e).abs() / (e * e);
    println!("objective² against predict's E_Spos²: relative {rel:e}");
    assert!(rel < 1e-9, "{} vs {e}: {rel:e}", r.optimised.objective);
    // Lower than every random grid's and than the D-optimal grid's prediction.
    assert!(
        r.optimised.objective < r.random.indices["objective"].min,
        "{} vs {:?}",
        r.optimised.objective,
        r.random.indices["objective"]
    );
    opts.objective = Objective::D;
    let d = plan::plan(&model, &physics, &opts).unwrap();
    let e_d = e_spos(&d.grid);
    println!("predicted E_Spos: objective predicted {e:e} m, D-optimal {e_d:e} m");
    assert!(e < e_d, "{e} vs D-optimal {e_d}");
    // Refused where it cannot predict: no noise, no control poses, a
    // gripper frame fitted over the poses; and `plan` has no control poses.
    opts.objective = Objective::Predicted;
    let err = |m: &wirecal::model::Model, ph: &PhysicsConfig, c: &[wirecal::model::poses::Pose]| {
        plan::plan_with_control(m, ph, &opts, c)
            .err()
            .expect("refused")
            .to_string()
    };
    assert!(err(&model, &PhysicsConfig::ideal(), &control).contains("no noise"));
    assert!(err(&model, &physics, &[]).starts_with("control 0: "));
    let two = crate::fixtures::model("portal", Some(2));
    assert!(err(&two, &physics, &control).contains("gripper point"));
    let (ok, out, _) = crate::fixtures::wirecal(&["plan-poses", "--help"]);
    assert!(
        ok && out.contains("predicted: The predicted E_Spos"),
        "{out}"
    );
}

/// The predicted objective on the seven-joint FR3 (assets/rigs/fr3-isotropic.toml,
/// the bench's physics for seven joints): the chosen grid's objective is
/// `predict`'s E_Spos of that grid, as for the 6R arm above; physics of six
/// joints' figures is refused naming the robot. Then `wirecal plan-poses`
/// on scenarios/fr3.toml runs to the end (draw, feasibility, the exchange on
/// the prediction, the grids' prediction, the outputs) with a small
/// candidate count.
#[test]
fn the_predicted_objective_plans_a_seven_joint_arm() {
    use wirecal::design::predict::{self, NoiseBudget};
    let root = env!("CARGO_MANIFEST_DIR");
    let robot = wirecal::model::Robot::load(&format!("{root}/assets/robots/fr3.toml")).unwrap();
    let rig = wirecal::model::Rig::load(&format!("{root}/assets/rigs/fr3-isotropic.toml")).unwrap();
    let model = wirecal::model::Model::try_new(robot, rig).unwrap();
    let physics = PhysicsConfig::for_robot(model.robot());
    let control = poses::uniform(&model.rig().workspace, 12, 5);
    let opts = plan::GridOptions {
        n: 20,
        candidates: 300,
        objective: Objective::Predicted,
        full_range: false,
        seed: 3,
        random_grids: 4,
        priority: Default::default(),
        rtol: wirecal::identify::RTOL,
    };
    let p = plan::plan_with_control(&model, &physics, &opts, &control).unwrap();
    let r = &p.report;
    assert_eq!(p.grid.len(), 20);
    assert!(p.grid.iter().all(|q| q.len() == 7));
    let budget = NoiseBudget::from_bench(&model.rig().hardware, &physics, 0.0);
    assert_eq!(budget.joint_sigma.len(), 7);
    let settings = wirecal::identify::Settings {
        priority: opts.priority.clone(),
        rtol: opts.rtol,
        noise_sigma: Some(0.0),
        ..Default::default()
    };
    let pred = predict::predict(&model, &p.grid, &control, &budget, &settings).unwrap();
    assert_eq!(pred.subset().len(), r.subset.len());
    let e = pred.control().unwrap().e_spos;
    let rel = (r.optimised.objective.powi(2) - e * e).abs() / (e * e);
    println!("fr3: objective² against predict's E_Spos²: relative {rel:e} (E_Spos {e:e} m)");
    assert!(rel < 1e-9, "{} vs {e}: {rel:e}", r.optimised.objective);
    assert!(r.optimised.objective < r.random.indices["objective"].min);
    let e = plan::plan_with_control(&model, &PhysicsConfig::default(), &opts, &control)
        .err()
        .expect("six joints' physics refused")
        .to_string();
    assert!(e.contains("(one per joint of robot `fr3`), found 6"), "{e}");
    // Through the binary.
    let out = scratch("plan-fr3");
    let (code, _, stderr) = crate::fixtures::wirecal_code(&[
        "plan-poses",
        &format!("{root}/scenarios/fr3.toml"),
        "-n",
        "20",
        "--candidates",
        "300",
        "--random-grids",
        "3",
        "--control",
        "10",
        "--objective",
        "predicted",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(json["predicted"]["grid"]["calibration_poses"], 20);
    assert_eq!(
        json["predicted"]["random_e_spos"].as_array().unwrap().len(),
        3
    );
    let grid = std::fs::read_to_string(out.join("grid.toml")).unwrap();
    assert_eq!(grid.matches("[[pose]]").count(), 20);
    let first = grid.lines().find(|l| l.starts_with("q_deg")).unwrap();
    assert_eq!(first.matches(',').count(), 6, "seven angles: {first}");
    std::fs::remove_dir_all(&out).unwrap();
}
