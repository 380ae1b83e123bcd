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

fn ur5e_track() -> Robot {
    Robot::load(&format!("{ROOT}/assets/robots/ur5e-track.urdf")).unwrap()
}

/// A rig asset's `prismatic_joints` values are metres as written, the
/// others degrees; the asset writer writes them back the same way; a rig
/// whose list is not the robot's prismatic joints is refused naming both.
#[test]
fn a_rig_gives_a_prismatic_joints_home_and_workspace_in_metres_and_must_match_the_robot() {
    let text =
        std::fs::read_to_string(format!("{ROOT}/assets/rigs/ur5e-track-isotropic.toml")).unwrap();
    let src = |text: String| Source {
        path: "track.toml".into(),
        text,
    };
    let rig = Rig::parse(&src(text.clone())).unwrap();
    assert_eq!(rig.prismatic_joints, vec![0]);
    assert_eq!(rig.home[0], 0.75);
    assert_eq!(rig.workspace[0], (0.375, 1.125));
    assert_eq!(rig.home[1], 180f64.to_radians());
    assert_eq!(rig.workspace[1], (160f64.to_radians(), 200f64.to_radians()));
    // Written back: the same numbers, metres and degrees as read.
    let again = wirecal::model::rig_toml::to_toml(&rig, "").unwrap();
    assert!(
        again.contains("prismatic_joints = [1]\nhome_deg = [0.75, 180.0,"),
        "{again}"
    );
    let back = Rig::parse(&src(again)).unwrap();
    assert_eq!(
        (back.home, back.workspace),
        (rig.home, rig.workspace.clone())
    );
    let model = Model::try_new(ur5e_track(), rig).unwrap();
    assert_eq!(model.home()[0], 0.75);

    // Without the list the track's 0.75 would be degrees: refused, not read as 0.013 m.
    let bare = Rig::parse(&src(text.replace("prismatic_joints = [1]\n", ""))).unwrap();
    let e = Model::try_new(ur5e_track(), bare).unwrap_err().to_string();
    println!("{e}");
    for want in [
        "rig `ur5e-track-isotropic`",
        "joints []",
        "expected [1]",
        "`ur5e-track`",
    ] {
        assert!(e.contains(want), "{want}: {e}");
    }
    // A list on a rig for an all-revolute arm, and one out of range.
    let seven = text.replace("ur5e-track-isotropic", "seven");
    let e = Model::try_new(fr3(), Rig::parse(&src(seven)).unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("joints [1]") && e.contains("expected []"), "{e}");
    for (list, want) in [
        ("[8]", "expected joint numbers in 1..=7"),
        ("[2, 1]", "ascending"),
    ] {
        let e = Rig::parse(&src(text.replace(
            "prismatic_joints = [1]",
            &format!("prismatic_joints = {list}"),
        )))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("prismatic_joints") && e.contains(want),
            "{list}: {e}"
        );
    }
}

/// The planner's nominal checks place a seven-joint arm's wires at its
/// tool: with each sensor's range narrowed to ±5 mm about the distance the
/// test computes from the tool frame, the pose is clear (the seventh
/// joint's frame, 0.107 m short of the FR3's flange, is not); and an arm with
/// link shapes (the UR5e on its track) is checked along its links.
#[test]
fn the_planner_checks_a_seven_joint_arms_wires_at_its_tool() {
    use wirecal::design::plan::NominalRig;
    use wirecal::kinematics;
    let rig = Rig::load(&format!("{ROOT}/assets/rigs/fr3-isotropic.toml")).unwrap();
    let model = Model::try_new(fr3(), rig.clone()).unwrap();
    let x = model.nominal_params();
    let q = wirecal::model::poses::uniform(&model.rig().workspace, 1, 3)[0];
    let tool = kinematics::tool_frame(&model, &x, &q);
    let mut narrowed = rig;
    for s in &mut narrowed.sensors {
        let d =
            (tool.point(&narrowed.gripper[s.gripper].xyz) - narrowed.ground[s.ground].xyz).norm();
        s.range = (d - 0.005, d + 0.005);
    }
    let model = Model::try_new(fr3(), narrowed).unwrap();
    let physics = PhysicsConfig::for_robot(model.robot());
    let planner = NominalRig::new(&model, &physics).unwrap();
    let found = planner.check(&q);
    assert!(found.is_empty(), "{found:?}");

    let track = Model::try_new(
        ur5e_track(),
        Rig::load(&format!("{ROOT}/assets/rigs/ur5e-track-isotropic.toml")).unwrap(),
    )
    .unwrap();
    let planner = NominalRig::new(&track, &PhysicsConfig::for_robot(track.robot())).unwrap();
    assert!(planner.check(&track.rig().home).is_empty());
    let poses = wirecal::model::poses::uniform(&track.rig().workspace, 30, 4);
    let clear = poses.iter().filter(|q| planner.check(q).is_empty()).count();
    println!("ur5e-track: {clear} of 30 poses clear on the nominal rig");
    assert!(clear > 0);
}

/// The FR3's collision capsules are Franka's self-collision model as
/// published (franka_arm.xacro): at the zero pose link 1's runs from the
/// floor to 0.283 m up the first axis, and link 7's knob sits 0.06 m off its
/// axis at 45° (its `_sc` frame's yaw).
#[test]
fn the_fr3_carries_frankas_self_collision_capsules() {
    use wirecal::model::Shape;
    let robot = fr3();
    let counts: Vec<usize> = robot.joints.iter().map(|j| j.link.shapes.len()).collect();
    assert_eq!(counts, [1, 1, 1, 1, 2, 1, 2]);
    assert_eq!(robot.base_shapes.len(), 1);
    let model = Model::try_new(
        robot,
        Rig::load(&format!("{ROOT}/assets/rigs/fr3-isotropic.toml")).unwrap(),
    )
    .unwrap();
    let frames = wirecal::kinematics::link_frames(&model, &model.nominal_params(), &[0.0; 7]);
    let ends = |j: usize, k: usize| match &model.robot().joints[j].link.shapes[k] {
        Shape::Capsule { a, b, radius } => (
            frames[j].point(&(*a).into()),
            frames[j].point(&(*b).into()),
            *radius,
        ),
        other => panic!("{other:?}"),
    };
    let (a, b, r) = ends(0, 0);
    assert!((a - nalgebra::Vector3::zeros()).norm() < 1e-12, "{a}");
    assert!(
        (b - nalgebra::Vector3::new(0.0, 0.0, 0.283)).norm() < 1e-12,
        "{b}"
    );
    assert_eq!(r, 0.06);
    // Back in link 7's frame: 0.055 and 0.065 m off the axis, at 45°.
    let (a, b, r) = ends(6, 1);
    let back = frames[6].inverse();
    for (p, off) in [(back.point(&a), 0.055), (back.point(&b), 0.065)] {
        assert!(
            (p.x.hypot(p.y) - off).abs() < 1e-6
                && (p.y.atan2(p.x) - std::f64::consts::FRAC_PI_4).abs() < 1e-5,
            "{p}"
        );
    }
    assert_eq!(r, 0.03);
}

/// The robot TOML export of an arm with a prismatic joint reads back as
/// that arm: the joint prismatic, its range in metres, the same tool at any
/// pose (a revolute `range_deg` of 0 … 85.9° stood for the track's 1.5 m).
#[test]
fn a_prismatic_arm_exported_as_toml_reads_back_as_the_same_arm() {
    use wirecal::model::JointKind;
    let track = ur5e_track();
    let text = wirecal::report::export::robot_toml(&track, "exported");
    assert!(
        text.contains("kind = \"prismatic\"\nrange_m = [0.0, 1.5]"),
        "{text}"
    );
    let back = Robot::parse_serial(&Source {
        path: "exported.toml".into(),
        text,
    })
    .unwrap();
    let kinds: Vec<JointKind> = back.joints.iter().map(|j| j.kind).collect();
    assert_eq!(kinds[0], JointKind::Prismatic);
    assert!(kinds[1..].iter().all(|k| *k == JointKind::Revolute));
    assert_eq!(back.ranges(), track.ranges());
    for q in wirecal::model::poses::uniform(&track.ranges(), 20, 9) {
        let (a, b) = (track.nominal_tool(&q), back.nominal_tool(&q));
        assert!(
            (a.p - b.p).norm() < 1e-12 && (a.r - b.r).norm() < 1e-12,
            "{q:?}"
        );
    }
}
