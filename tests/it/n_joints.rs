//! The shared types for arms of any joint count (issue 32): a rig's home and
//! workspace of one value per joint, robots of 1 to 12 joints loaded as any
//! asset, the bench's per-joint physics resolved against the robot.

use std::path::Path;
use wirecal::bench::PhysicsConfig;
use wirecal::model::{Model, Rig, Robot, Source};
use wirecal::study::{pipeline, scenario};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn fr3() -> Robot {
    Robot::load(&format!("{ROOT}/assets/robots/fr3.toml")).unwrap()
}

/// A scenario beside the shipped ones (so `../assets/…` resolves), loaded
/// from `text`.
fn scenario(text: &str) -> wirecal::Result<scenario::Loaded> {
    scenario::load_text(&Path::new(ROOT).join("scenarios/n-joints.toml"), text)
}

#[test]
fn robot_load_reads_any_serial_chain_and_a_6r_rig_is_refused_for_a_7_joint_arm() {
    let fr3 = fr3();
    assert_eq!(fr3.joints.len(), 7);
    assert_eq!(fr3.ranges().len(), 7);
    let track = Robot::load(&format!("{ROOT}/assets/robots/ur5e-track.urdf")).unwrap();
    assert_eq!(track.joints.len(), 7);
    let e = Model::try_new(fr3, Rig::load("isotropic").unwrap())
        .unwrap_err()
        .to_string();
    println!("{e}");
    for want in ["rig `isotropic`", "6 joint values", "expected 7", "`fr3`"] {
        assert!(e.contains(want), "{want}: {e}");
    }
}

#[test]
fn a_rig_asset_takes_a_home_and_workspace_of_any_length_and_refuses_unequal_ones() {
    let rig = |home: &str, lo: &str, hi: &str| {
        let text = std::fs::read_to_string(format!("{ROOT}/assets/rigs/isotropic.toml"))
            .unwrap()
            .replace("home_deg = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", home)
            .replacen("min_deg = [", lo, 1)
            .replacen("max_deg = [", hi, 1);
        Rig::parse(&Source {
            path: "seven.toml".into(),
            text,
        })
    };
    let seven = rig(
        "home_deg = [0, 5, 0, -60, 0, 90, 0]",
        "min_deg = [-20, ",
        "max_deg = [20, ",
    )
    .unwrap();
    assert_eq!(seven.home.len(), 7);
    assert_eq!(seven.workspace.len(), 7);
    assert_eq!(seven.home[3], (-60f64).to_radians());
    assert_eq!(
        seven.workspace[1],
        ((-25f64).to_radians(), 25f64.to_radians())
    );
    assert_eq!(
        seven.workspace[0],
        ((-20f64).to_radians(), 20f64.to_radians())
    );
    let m = Model::try_new(fr3(), seven).unwrap();
    assert_eq!(m.home().len(), 7);
    let e = rig(
        "home_deg = [0, 5, 0, -60, 0, 90, 0]",
        "min_deg = [",
        "max_deg = [",
    )
    .unwrap_err()
    .to_string();
    println!("{e}");
    assert!(
        e.contains("workspace.min_deg") && e.contains("expected 7 angles") && e.contains("found 6"),
        "{e}"
    );
}

#[test]
fn the_physics_defaults_for_a_6r_arm_are_the_old_ones_and_other_arms_follow_the_rule() {
    let six = Robot::load("doghi").unwrap();
    assert_eq!(PhysicsConfig::for_robot(&six), PhysicsConfig::default());
    let d = PhysicsConfig::default();
    let seven = PhysicsConfig::for_robot(&fr3());
    // Joints 1 to 4 take the 6R arm's joints 1 to 3 values, 5 to 7 the wrist's.
    let arm_wrist = |v: &[f64]| [v[0], v[0], v[0], v[0], v[3], v[3], v[3]];
    assert_eq!(seven.stiffness, arm_wrist(&d.stiffness));
    assert_eq!(seven.joint_repeatability, arm_wrist(&d.joint_repeatability));
    assert_eq!(seven.lost_motion, arm_wrist(&d.lost_motion));
    // A prismatic joint (the track of the UR5e's) takes a ball-screw axis's, in m and N/m.
    let track = PhysicsConfig::for_robot(
        &Robot::load(&format!("{ROOT}/assets/robots/ur5e-track.urdf")).unwrap(),
    );
    assert_eq!(
        (
            track.stiffness[0],
            track.joint_repeatability[0],
            track.lost_motion[0]
        ),
        (2e8, 2e-6, 5e-6)
    );
    assert_eq!(track.stiffness[1..], d.stiffness[..]);
    assert_eq!(track.lost_motion[1..], d.lost_motion[..]);
}

#[test]
fn a_scenario_resolves_its_per_joint_physics_against_its_robot() {
    let fr3 = "name = \"x\"\n[robot]\nasset = \"../assets/robots/fr3.toml\"\n";
    // Not given: the robot's defaults.
    let loaded = scenario(fr3).unwrap();
    assert_eq!(
        loaded.scenario.physics,
        PhysicsConfig::for_robot(&self::fr3())
    );
    // Given with the robot's count: kept.
    let text =
        format!("{fr3}[physics]\nlost_motion = [1e-3, 1e-3, 1e-3, 1e-3, 2e-3, 2e-3, 2e-3]\n");
    assert_eq!(
        scenario(&text).unwrap().scenario.physics.lost_motion[6],
        2e-3
    );
    // Given with a 6R count: refused with the key, both counts and the robot.
    let text = format!("{fr3}[physics]\nlost_motion = [1e-3, 1e-3, 1e-3, 2e-3, 2e-3, 2e-3]\n");
    let e = scenario(&text).unwrap_err().to_string();
    println!("{e}");
    for want in [
        "physics.lost_motion",
        "expected 7 values",
        "found 6",
        "`fr3`",
    ] {
        assert!(e.contains(want), "{want}: {e}");
    }
    // A 6R scenario without them has the old defaults.
    let six = scenario("name = \"x\"\n").unwrap();
    assert_eq!(six.scenario.physics, PhysicsConfig::default());
    // The scenario's 6R rig for the 7-joint arm: refused naming the rig and the counts.
    let loaded = scenario(fr3).unwrap();
    let e = pipeline::model(&loaded, &loaded.scenario.rig)
        .unwrap_err()
        .to_string();
    println!("{e}");
    for want in ["rig `isotropic`", "6 joint values", "expected 7"] {
        assert!(e.contains(want), "{want}: {e}");
    }
}
