//! Pose-grid files: the poses a scenario visits, in order, one `[[pose]]`
//! table each with `q_deg = [q1, …, qN]` (one value per joint of the robot:
//! degrees, metres for a prismatic joint), after an optional `[plan]` table
//! that says how the grid was made (`wirecal plan-poses` writes it; readers
//! ignore it).
//!
//! ```toml
//! [plan]
//! objective = "o1"
//!
//! [[pose]]
//! q_deg = [10.0, -35.5, 60.25, 0.0, 45.0, -90.0]
//! ```

use crate::error::{Error, Result};
use crate::model::assets;
use crate::model::poses::Pose;
use crate::model::robot::{JointKind, Robot};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::Path;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    /// How the grid was made: for the reader, not for wirecal.
    #[serde(default, rename = "plan")]
    _plan: Option<toml::Table>,
    #[serde(default)]
    pose: Vec<Entry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    q_deg: Vec<f64>,
}

/// Reads a grid from `text` (reported as `path`); every pose must hold one
/// value per joint of `ranges` (the robot's, rad or m) and be inside them;
/// `kinds` are the joints' (a prismatic joint's value is metres, not degrees).
pub(crate) fn parse(
    path: &Path,
    text: &str,
    ranges: &[(f64, f64)],
    kinds: &[JointKind],
) -> Result<Vec<Pose>> {
    let file: File = assets::parse_toml(path, text)?;
    let joints = ranges.len();
    if file.pose.is_empty() {
        return Err(Error::at(
            path,
            "pose",
            format!("expected at least one [[pose]] table with q_deg = [{joints} angles]"),
        ));
    }
    let located =
        |place: String, msg: String| assets::with_location(Error::at(path, place, msg), text);
    file.pose
        .iter()
        .enumerate()
        .map(|(i, e)| {
            if e.q_deg.len() != joints {
                return Err(located(
                    format!("pose[{i}].q_deg"),
                    format!(
                        "expected {joints} joint values (degrees; metres for a prismatic joint), found {}",
                        e.q_deg.len()
                    ),
                ));
            }
            let mut q = Pose::zeros(joints);
            for (j, d) in e.q_deg.iter().enumerate() {
                let (lo, hi) = ranges[j];
                let prismatic = kinds.get(j) == Some(&JointKind::Prismatic);
                let a = if prismatic { *d } else { d.to_radians() };
                if !(d.is_finite() && (lo..=hi).contains(&a)) {
                    return Err(located(
                        format!("pose[{i}].q_deg[{j}]"),
                        if prismatic {
                            format!(
                                "joint {} (prismatic) at {d} m: expected a finite travel in the robot's range [{lo:.4} m, {hi:.4} m]",
                                j + 1
                            )
                        } else {
                            format!(
                                "joint {} at {d}°: expected a finite angle in the robot's range [{:.3}°, {:.3}°]",
                                j + 1,
                                lo.to_degrees(),
                                hi.to_degrees()
                            )
                        },
                    ));
                }
                q[j] = a;
            }
            Ok(q)
        })
        .collect()
}

/// Reads a grid file of `robot`'s joints; every pose must be inside its ranges.
pub(crate) fn read(path: &Path, robot: &Robot) -> Result<Vec<Pose>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let kinds: Vec<JointKind> = robot.joints.iter().map(|j| j.kind).collect();
    parse(path, &text, &robot.ranges(), &kinds)
}

/// The grid file's text: `header` lines as `[plan]` keys (values already
/// TOML), then the poses, each joint in degrees, or in metres where `kinds`
/// say it is prismatic (`kinds` empty: every joint revolute).
pub fn render(header: &[(&str, String)], poses: &[Pose], kinds: &[JointKind]) -> String {
    let mut s = String::from(
        "# A pose grid written by `wirecal plan-poses` (docs/scenarios.md, [poses] file).\n\n[plan]\n",
    );
    for (k, v) in header {
        let _ = writeln!(s, "{k} = {v}");
    }
    for q in poses {
        let deg: Vec<String> = q
            .iter()
            .enumerate()
            .map(|(j, a)| match kinds.get(j) {
                Some(JointKind::Prismatic) => format!("{a:?}"),
                _ => format!("{:?}", a.to_degrees()),
            })
            .collect();
        let _ = write!(s, "\n[[pose]]\nq_deg = [{}]\n", deg.join(", "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::robot::JOINTS;

    const RANGES: [(f64, f64); JOINTS] = [(-3.0, 3.0); JOINTS];
    const KINDS: [JointKind; JOINTS] = [JointKind::Revolute; JOINTS];

    #[test]
    fn round_trip() {
        let poses = vec![
            Pose::from([0.1, -0.2, 0.3, 1.0, -1.5, 2.0]),
            Pose::zeros(JOINTS),
        ];
        let text = render(&[("objective", "\"o1\"".into())], &poses, &KINDS);
        let back = parse(Path::new("g.toml"), &text, &RANGES, &KINDS).unwrap();
        for (a, b) in poses.iter().zip(&back) {
            for j in 0..JOINTS {
                assert!((a[j] - b[j]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn bad_entries_name_the_file_and_line() {
        let text = "[[pose]]\nq_deg = [0, 0, 0, 0, 0, 0]\n\n[[pose]]\nq_deg = [0, 0, 0]\n";
        let e = parse(Path::new("g.toml"), text, &RANGES, &KINDS).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("g.toml") && msg.contains("pose[1].q_deg") && msg.contains("line 5"),
            "{msg}"
        );
        let text = "[[pose]]\nq_deg = [0, 0, 0, 0, 500, 0]\n";
        let msg = parse(Path::new("g.toml"), text, &RANGES, &KINDS)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("pose[0].q_deg[4]") && msg.contains("line 2") && msg.contains("joint 5"),
            "{msg}"
        );
        let msg = parse(Path::new("g.toml"), "[[pose]]\nq = [1]\n", &RANGES, &KINDS)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("line 2"), "{msg}");
        assert!(parse(Path::new("g.toml"), "[plan]\n", &RANGES, &KINDS).is_err());
    }

    /// A seven-joint robot's grid holds seven values a pose (a prismatic
    /// joint's in metres), and six are refused; a travel past its range is
    /// named in metres.
    #[test]
    fn a_grid_takes_the_robot_s_joint_count_and_kinds() {
        let mut seven = [(-3.0, 3.0); 7];
        seven[0] = (0.0, 1.5);
        let mut kinds = [JointKind::Revolute; 7];
        kinds[0] = JointKind::Prismatic;
        let poses = vec![Pose::from([0.4, -0.2, 0.3, 1.0, -1.5, 2.0, 0.5])];
        let text = render(&[], &poses, &kinds);
        assert!(text.contains("q_deg = [0.4, -11.459"), "{text}");
        let back = parse(Path::new("g.toml"), &text, &seven, &kinds).unwrap();
        assert_eq!(back.len(), 1);
        assert!((0..7).all(|j| (poses[0][j] - back[0][j]).abs() < 1e-15));
        let six = "[[pose]]\nq_deg = [0, 0, 0, 0, 0, 0]\n";
        let msg = parse(Path::new("g.toml"), six, &seven, &kinds)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains(
                "expected 7 joint values (degrees; metres for a prismatic joint), found 6"
            ),
            "{msg}"
        );
        let far = "[[pose]]\nq_deg = [2, 0, 0, 0, 0, 0, 0]\n";
        let msg = parse(Path::new("g.toml"), far, &seven, &kinds)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("joint 1 (prismatic) at 2 m"), "{msg}");
    }
}
