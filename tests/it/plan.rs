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
fn verdict(reasons: &[Infeasible]) -> Vec<String> {
    let mut v: Vec<String> = reasons
        .iter()
        .map(|r| match r {
            Infeasible::JointRange { joint, .. } => format!("range {joint}"),
            Infeasible::WireRange { sensor, .. } => format!("wire range {sensor}"),
            Infeasible::GuideAngle { sensor, .. } => format!("angle {sensor}"),
            Infeasible::WireContact { sensor, what } => format!("contact {sensor} {what}"),
            Infeasible::WiresTooClose { a, b, .. } => format!("close {a} {b}"),
            Infeasible::Collision { a, b } => format!("collision {a} {b}"),
        })
        .collect();
    v.sort();
    v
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
        };
        let physics = PhysicsConfig::ideal();
        let mut bench = Bench::new(&model, &truth, &physics, 3).unwrap();
        let planner = NominalRig::new(&model, &physics).unwrap();
        // Full ranges reject for every reason; the workspace gives feasible poses.
        let mut set = poses::uniform(&model.robot.ranges(), 60, 11);
        set.extend(poses::uniform(&model.rig.workspace, 30, 12));
        let (mut feasible, mut kinds) = (0, std::collections::BTreeSet::new());
        for q in &set {
            let v = bench.visit(q).unwrap();
            let bench_verdict = match &v.outcome {
                Outcome::Measured(_) => Vec::new(),
                Outcome::Infeasible(r) => r.clone(),
            };
            let mine = planner.check(q);
            assert_eq!(verdict(&mine), verdict(&bench_verdict), "{rig}, q = {q:?}");
            feasible += usize::from(mine.is_empty());
            kinds.extend(mine.iter().map(plan::feasible::kind));
        }
        println!(
            "{rig}: {feasible} of {} feasible; reasons seen: {kinds:?}",
            set.len()
        );
        assert!(feasible >= 10 && feasible < set.len(), "{rig}: {feasible}");
        assert!(kinds.len() >= 3, "{rig}: {kinds:?}");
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
        rtol: wirecal::identify::identifiability::RTOL,
    };
    let p = plan::plan(&model, &physics, &opts).unwrap();
    let r = &p.report;
    assert_eq!(p.grid.len(), 24);
    assert!(r.feasible > 24 && r.feasible < 600, "{}", r.feasible);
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
            rtol: wirecal::identify::identifiability::RTOL,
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
    ];
    std::fs::write(dir.join("grid.toml"), plan::grid::render(&[], &grid)).unwrap();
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
    let control = poses::uniform(&model.rig.workspace, 12, 5);
    let mut opts = plan::GridOptions {
        n: 20,
        candidates: 400,
        objective: Objective::Predicted,
        full_range: false,
        seed: 3,
        random_grids: 6,
        priority: Default::default(),
        rtol: wirecal::identify::identifiability::RTOL,
    };
    let p = plan::plan_with_control(&model, &physics, &opts, &control).unwrap();
    let r = &p.report;
    assert_eq!(p.grid.len(), 20);
    // The independent computation: `predict` on the final grid, with the
    // subset it chooses itself on the grid's poses (the same count; which
    // ground coordinates hold the gauge may differ, and the aligned error
    // does not depend on it).
    let budget = NoiseBudget::from_bench(&model.rig.hardware, &physics, 0.0);
    let settings = wirecal::identify::Settings {
        priority: opts.priority.clone(),
        rtol: opts.rtol,
        ..Default::default()
    };
    let e_spos = |grid: &[wirecal::model::poses::Pose]| {
        let pred = predict::predict(&model, grid, &control, &budget, &settings).unwrap();
        assert_eq!(pred.subset.len(), r.subset.len());
        pred.control.unwrap().e_spos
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
    assert!(err(&model, &physics, &[]).contains("--control"));
    let two = crate::fixtures::model("portal", Some(2));
    assert!(err(&two, &physics, &control).contains("gripper point"));
    let (ok, out, _) = crate::fixtures::wirecal(&["plan-poses", "--help"]);
    assert!(
        ok && out.contains("predicted: The predicted E_Spos"),
        "{out}"
    );
}
