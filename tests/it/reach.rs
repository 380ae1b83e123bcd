//! Poses the wires can reach: with the planned route and the check along
//! the moves on, a scenario draws until `count` poses pass the planner's
//! rule from home on the nominal model; otherwise it draws as before.

use crate::fixtures::scratch;
use wirecal::bench::{Infeasible, Outcome};
use wirecal::design::plan::{self, NominalRig};
use wirecal::model::poses;
use wirecal::seeds::Seeds;
use wirecal::study::{pipeline, scenario};

/// The default scenario with `overrides`, one split of 5 poses.
fn loaded(overrides: &[&str]) -> scenario::Loaded {
    let mut o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    o.push("identification.splits=[5]".into());
    scenario::load(None, &o, None).unwrap()
}

/// Every drawn pose's straight path from home is clear by the planner's own
/// check re-run on it; the draw skipped some of `poses::uniform`'s (so the
/// rule did something), kept the rest in their order, and is the same twice.
#[test]
fn the_reachable_draw_keeps_the_uniform_poses_whose_path_from_home_is_clear() {
    let l = loaded(&["poses.count=16"]);
    let s = &l.scenario;
    assert!(s.physics.check_moves, "the check is on by default");
    let model = pipeline::model(&l, &s.rig).unwrap();
    let seed = Seeds::from_master(s.seed).poses;
    let drawn = pipeline::pose_set(s, &model, seed).unwrap();
    assert_eq!(drawn.len(), 16);
    assert_eq!(drawn, pipeline::pose_set(s, &model, seed).unwrap());

    let rig = NominalRig::new(&model, &s.physics).unwrap();
    let home = model.rig().home;
    let candidates = poses::uniform(&model.rig().workspace, 16 * 20, seed);
    let passing: Vec<usize> = (0..candidates.len())
        .filter(|&k| rig.check_move(&home, &candidates[k]).is_empty())
        .take(16)
        .collect();
    let clear: Vec<_> = passing.iter().map(|&k| candidates[k]).collect();
    assert_eq!(drawn, clear);
    // The draw says how many candidates it took: up to the 16th passing one.
    let (again, used) = plan::route::reachable(
        &[(&rig, home)],
        poses::uniform_stream(&model.rig().workspace, seed),
        16,
        None,
    )
    .unwrap();
    assert_eq!((again, used), (drawn.clone(), passing[15] + 1));
    for q in &drawn {
        assert!(rig.check_move(&home, q).is_empty(), "{q:?}");
    }
    assert_ne!(drawn, candidates[..16], "some of the first 16 draws clash");
}

/// With `route = "draw"` or the check off, the draw is `poses::uniform`'s.
#[test]
fn without_the_planned_route_the_draw_is_uniform() {
    for o in [
        ["poses.count=16", "poses.route=\"draw\""],
        ["poses.count=16", "physics.check_moves=false"],
    ] {
        let l = loaded(&o);
        let s = &l.scenario;
        let model = pipeline::model(&l, &s.rig).unwrap();
        let seed = Seeds::from_master(s.seed).poses;
        assert_eq!(
            pipeline::pose_set(s, &model, seed).unwrap(),
            poses::uniform(&model.rig().workspace, 16, seed),
            "{o:?}"
        );
    }
}

/// Too few candidates pass: an error at `poses.count` (or `poses.control`)
/// saying how many of how many, never a short set. A 0.5 m wire clearance
/// no pose of the isotropic rig meets (its wires share ends in pairs and
/// leave three nozzle pairs) makes every candidate fail.
#[test]
fn too_few_reachable_poses_is_an_error_naming_the_key() {
    let l = loaded(&["poses.count=5", "physics.wire_clearance=0.5"]);
    let s = &l.scenario;
    let model = pipeline::model(&l, &s.rig).unwrap();
    let e = pipeline::pose_set(s, &model, 1).unwrap_err().to_string();
    assert!(
        e.contains("poses.count") && e.contains("found 0 of the 100 candidates"),
        "{e}"
    );

    let dir = scratch("reach-control");
    std::fs::write(
        dir.join("grid.toml"),
        plan::grid::render(
            &[],
            &[poses::Pose::from([0.0, 0.1, 0.2, 0.0, 0.3, 0.0])],
            &[],
        ),
    )
    .unwrap();
    std::fs::write(
        dir.join("s.toml"),
        "name = \"g\"\n[poses]\nfile = \"grid.toml\"\ncontrol = 3\n[physics]\nwire_clearance = 0.5\n[identification]\nsplits = [1]\n",
    )
    .unwrap();
    let l = scenario::load(Some(&dir.join("s.toml")), &[], None).unwrap();
    let model = pipeline::model(&l, &l.scenario.rig).unwrap();
    let e = pipeline::pose_set(&l.scenario, &model, 1)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("poses.control") && e.contains("found 0 of the 60 candidates"),
        "{e}"
    );
    // The run names the scenario file.
    let e = pipeline::run_single(&l, &dir.join("log.mcap"), &mut |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("s.toml") && e.contains("poses.control"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A grid file is used as given: its poses the wires cannot reach from home
/// are refused before the run, and the simulation counts them (and the
/// route's detours and reorderings) as the route planned them; the control
/// poses after it are drawn reachable. The refusals are re-checked here
/// with the planner's own check, pose by pose.
#[test]
fn a_grid_is_routed_as_given_and_the_route_is_counted() {
    let l = loaded(&[]);
    let model = pipeline::model(&l, &l.scenario.rig).unwrap();
    let grid = poses::uniform(&model.rig().workspace, 8, 5);
    let rig = NominalRig::new(&model, &l.scenario.physics).unwrap();
    let home = model.rig().home;
    let unreachable = grid
        .iter()
        .filter(|q| !rig.check_move(&home, q).is_empty())
        .count();
    assert!(unreachable > 0, "the test needs a pose to refuse");

    let dir = scratch("reach-grid");
    std::fs::write(dir.join("grid.toml"), plan::grid::render(&[], &grid, &[])).unwrap();
    std::fs::write(
        dir.join("s.toml"),
        "name = \"g\"\n[poses]\nfile = \"grid.toml\"\ncontrol = 3\n[identification]\nsplits = [5]\n",
    )
    .unwrap();
    let l = scenario::load(Some(&dir.join("s.toml")), &[], None).unwrap();
    let s = &l.scenario;
    let poses = pipeline::pose_set(s, &model, Seeds::from_master(s.seed).poses).unwrap();
    assert_eq!(poses.len(), 11);
    for q in &poses[8..] {
        assert!(rig.check_move(&home, q).is_empty(), "control pose {q:?}");
    }
    let route = pipeline::route(s, &model, &poses, 8).unwrap();
    let sim = pipeline::simulate(s, model, s.seed, &mut |_| {}).unwrap();
    let refused_here = sim
        .visits
        .iter()
        .filter(|v| match &v.outcome {
            Outcome::Infeasible(r) => r
                .iter()
                .any(|r| matches!(r, Infeasible::Unreachable { .. })),
            _ => false,
        })
        .count();
    assert_eq!(sim.route.refused, unreachable);
    assert_eq!(refused_here, unreachable);
    assert_eq!(sim.route.detours, route.detours());
    assert_eq!(sim.route.reordered, route.reordered());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The route's counts reach report.json, report.md and the terminal
/// answer; a report without a route (a replayed log) says nothing of one.
#[test]
fn the_report_says_how_the_route_was_planned() {
    use wirecal::bench::RouteCounts;
    use wirecal::report::{Report, terminal};
    let model = crate::fixtures::model("isotropic", None);
    let mut report = Report::new(&model, "simulation", 0, Vec::new()).unwrap();
    let json: serde_json::Value = serde_json::from_str(&report.json().unwrap()).unwrap();
    assert!(json.get("route").is_none());
    assert!(!report.markdown().contains("Route:"));
    report.route = Some(RouteCounts {
        refused: 3,
        detours: 2,
        reordered: 5,
    });
    let json: serde_json::Value = serde_json::from_str(&report.json().unwrap()).unwrap();
    assert_eq!(json["route"]["refused"], 3);
    assert_eq!(json["route"]["detours"], 2);
    assert_eq!(json["route"]["reordered"], 5);
    let line = "Route: 3 poses refused before the run";
    assert!(report.markdown().contains(line), "{}", report.markdown());
    let answer = terminal::answer(&report);
    assert!(
        answer.contains(line)
            && answer.contains("2 reached through home, 5 visited out of list order"),
        "{answer}"
    );
}
