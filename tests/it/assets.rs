//! Bad assets are rejected with the file, the key and what was expected.

use wirecal::model::Rig;
use wirecal::model::Robot;
use wirecal::model::{BUILTIN_RIGS, BUILTIN_ROBOTS, Source};

fn builtin(list: &[(&str, &str)], name: &str) -> String {
    list.iter().find(|(n, _)| *n == name).unwrap().1.to_string()
}

fn robot_err(text: String) -> String {
    Robot::parse(&Source {
        path: "bad/robot.toml".into(),
        text,
    })
    .unwrap_err()
    .to_string()
}

fn rig_err(text: String) -> String {
    Rig::parse(&Source {
        path: "bad/rig.toml".into(),
        text,
    })
    .unwrap_err()
    .to_string()
}

#[test]
fn shipped_assets_load() {
    let robot = Robot::load("doghi").unwrap();
    assert_eq!(robot.joints.len(), 6);
    assert!((robot.joints[1].range.1 - 44f64.to_radians()).abs() < 1e-15);
    for rig in ["portal", "isotropic"] {
        let r = Rig::load(rig).unwrap();
        assert_eq!(r.sensors.len(), 6);
    }
    assert_eq!(Rig::load("isotropic").unwrap().gripper.len(), 3);
}

#[test]
fn unknown_keys_are_rejected_with_line_and_column() {
    let text = builtin(BUILTIN_ROBOTS, "doghi").replace("mass = 12.0", "mass = 12.0\nmas = 1.0");
    let e = robot_err(text);
    assert!(e.starts_with("bad/robot.toml: line "), "{e}");
    assert!(e.contains("unknown field `mas`"), "{e}");
}

#[test]
fn non_finite_numbers_are_rejected() {
    let text = builtin(BUILTIN_ROBOTS, "doghi").replace("mass = 12.0", "mass = nan");
    let e = robot_err(text);
    assert!(
        e.contains("joint[0].link.mass") && e.contains("finite"),
        "{e}"
    );
    let text = builtin(BUILTIN_RIGS, "portal")
        .replace("xyz = [1.20, 0.60, 1.90]", "xyz = [1.20, inf, 1.90]");
    let e = rig_err(text);
    assert!(
        e.contains("ground[0].xyz[1]") && e.contains("finite"),
        "{e}"
    );
}

#[test]
fn inverted_ranges_are_rejected() {
    let text = builtin(BUILTIN_ROBOTS, "doghi")
        .replace("range_deg = [-80.0, 44.0]", "range_deg = [44.0, -80.0]");
    let e = robot_err(text);
    assert!(
        e.contains("joint[1].range_deg") && e.contains("min < max"),
        "{e}"
    );
    let text =
        builtin(BUILTIN_RIGS, "portal").replacen("range = [0.05, 2.0]", "range = [2.0, 0.05]", 1);
    let e = rig_err(text);
    assert!(e.contains("sensor[0].range"), "{e}");
}

#[test]
fn inconsistent_pairings_are_rejected() {
    let portal = builtin(BUILTIN_RIGS, "portal");
    let e = rig_err(portal.replacen("gripper = \"G1\"", "gripper = \"G9\"", 1));
    assert!(e.contains("sensor[0].gripper") && e.contains("G9"), "{e}");
    // Two portal sensors on one gripper point, leaving another unused.
    let e = rig_err(portal.replacen("gripper = \"G2\"", "gripper = \"G1\"", 1));
    assert!(
        e.contains("gripper[0]") && e.contains("exactly one sensor"),
        "{e}"
    );
    let iso = builtin(BUILTIN_RIGS, "isotropic");
    let e = rig_err(iso.replacen("gripper = \"G1\"", "gripper = \"G2\"", 1));
    assert!(e.contains("exactly two sensors per gripper point"), "{e}");
    let e = rig_err(portal.replacen("name = \"B2\"", "name = \"B1\"", 1));
    assert!(e.contains("ground[1].name") && e.contains("twice"), "{e}");
}

#[test]
fn a_robot_needs_six_joints_and_a_missing_file_names_itself() {
    let text = builtin(BUILTIN_ROBOTS, "doghi");
    let cut = text.rfind("[[joint]]").unwrap();
    let gripper = text.find("[gripper]").unwrap();
    let e = robot_err(format!("{}{}", &text[..cut], &text[gripper..]));
    assert!(e.contains("expected 6 [[joint]] tables"), "{e}");
    let err = Rig::load("no/such/rig.toml").unwrap_err();
    let e = err.to_string();
    assert!(
        e.starts_with("no/such/rig.toml: ") && e.contains("portal, isotropic"),
        "{e}"
    );
    // A caller can tell a missing file from bad content, and act on the I/O
    // error, whose text the message already holds (so it is not the source).
    assert_eq!(err.kind(), wirecal::ErrorKind::Io);
    assert!(std::error::Error::source(&err).is_none());
    let io = err
        .underlying()
        .and_then(|s| s.downcast_ref::<std::io::Error>())
        .expect("the I/O error is underneath");
    assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
}
