//! The one-sided final approach (`poses.approach = "one-sided"`): the route
//! drives every pose through its pre-pose, so every joint's drive ends where
//! the play operator's closed form puts it after an upward motion, `q − w/2`
//! (the gear train's band `w`), at every pose; a direct route leaves the
//! sign to the visit order.

use wirecal::bench::OneSided;
use wirecal::design::plan::route::Step;
use wirecal::seeds::Seeds;
use wirecal::study::{pipeline, scenario};

/// The default scenario cut to `n` poses, the joints' repeatability off (so
/// the drives sit at the lost motion's closed form), with `more` overrides.
fn simulate(n: usize, more: &[&str]) -> (wirecal::bench::Simulation, scenario::Loaded) {
    let mut o: Vec<String> = vec![
        format!("poses.count={n}"),
        "physics.joint_repeatability=[0,0,0,0,0,0]".into(),
        "expect=[]".into(),
        format!("identification.splits=[{n}]"),
    ];
    o.extend(more.iter().map(|s| s.to_string()));
    let loaded = scenario::load(None, &o, None).unwrap();
    let s = &loaded.scenario;
    let model = pipeline::model(&loaded, &s.rig).unwrap();
    let sim = pipeline::simulate(s, model, s.seed, &mut |_| {}).unwrap();
    (sim, loaded)
}

#[test]
fn a_one_sided_approach_takes_up_every_joints_lost_motion_the_same_way() {
    let (sim, loaded) = simulate(
        10,
        &["poses.approach=\"one-sided\"", "poses.approach_deg=1.0"],
    );
    let w = &loaded.scenario.physics.lost_motion;
    let mut worst: f64 = 0.0;
    for v in &sim.visits {
        for ((drive, q), w) in v.truth.q_drive.iter().zip(&v.q).zip(w) {
            worst = worst.max((drive - (q - 0.5 * w)).abs());
        }
    }
    println!("one-sided: drives from q − w/2 by at most {worst:e} rad");
    assert!(worst < 1e-12, "{worst:e}");
    // Its route puts the pre-pose last on every step, one degree below.
    let s = &loaded.scenario;
    let poses = pipeline::pose_set(s, &sim.model, Seeds::from_master(s.seed).poses).unwrap();
    let route = pipeline::route(s, &sim.model, &poses, poses.len()).unwrap();
    let pre = OneSided::new(1f64.to_radians()).unwrap();
    for step in &route.steps {
        let Step::Drive { pose, via, .. } = step else {
            continue;
        };
        assert_eq!(
            via.last(),
            Some(&pre.pre_pose(&poses[*pose], &sim.model.robot().ranges()))
        );
    }
    // Directly, the sign follows the visit order: some drives sit above.
    let (direct, _) = simulate(10, &[]);
    let above = direct
        .visits
        .iter()
        .flat_map(|v| (0..6).map(move |j| v.truth.q_drive[j] - v.q[j]))
        .filter(|d| *d > 0.0)
        .count();
    assert!(above > 0, "no joint approached from above");
}

#[test]
fn an_approach_angle_outside_its_range_is_an_error_naming_the_key() {
    for bad in ["0", "-1", "90"] {
        let err = scenario::load(None, &[format!("poses.approach_deg={bad}")], None).unwrap_err();
        assert!(err.to_string().contains("poses.approach_deg"), "{err}");
    }
    let err = scenario::load(None, &["poses.approach=\"sideways\"".into()], None).unwrap_err();
    assert!(err.to_string().contains("one-sided"), "{err}");
    assert!(OneSided::new(f64::NAN).is_err());
    // A pre-pose stays in the joint ranges.
    let ranges = [(-1.0, 1.0); 6];
    let pre = OneSided::new(0.1)
        .unwrap()
        .pre_pose(&[-0.95, 0.0, 0.5, -1.0, 0.0, 0.0], &ranges);
    assert_eq!(pre, [-1.0, -0.1, 0.4, -1.0, -0.1, -0.1]);
}
