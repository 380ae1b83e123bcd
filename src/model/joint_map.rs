//! The map from a controller's joint readings to the model's joints.
//!
//! Some controllers report a joint relative to another: FANUC's J3 is the
//! forearm's angle from the horizontal, so a model whose third joint turns
//! the forearm relative to the upper arm has `q3 = J2 + J3`. A joint map is
//! the linear map `q = A·j` (the model's joints `q`, the controller's `j`),
//! written one model joint per entry as a sum of controller joints:
//!
//! ```toml
//! [robot]
//! joint_map = ["j1", "j2", "j2 + j3", "j4", "j5", "j6"]
//! ```
//!
//! A term is `jK`, `-jK` or `C*jK` (a number `C`). The map is square: one
//! entry per joint of the robot (1 to [`MAX_JOINTS`]), each a sum over the
//! controller's joints `j1..jN` of the same count; a map of another count
//! than its robot's joints is refused where the two meet
//! ([`JointMap::check_joints`]). Import applies it to the controller's
//! readings; the calibrated robot's export records it and `correct` takes and
//! writes controller joints through its inverse.

use crate::error::{Error, Result};
use crate::model::poses::Pose;
use crate::model::robot::{MAX_JOINTS, Robot};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A linear map from controller joints to model joints, `q = A·j`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<String>", into = "Vec<String>")]
pub struct JointMap {
    /// `A` (N × N), row i giving model joint `q(i+1)`.
    a: DMatrix<f64>,
    /// `A⁻¹`.
    inverse: DMatrix<f64>,
    /// The entries as written.
    text: Vec<String>,
}

impl JointMap {
    /// Parses the entries (`"j2 + j3"`, …), one per model joint, 1 to
    /// [`MAX_JOINTS`] of them; an error names the entry and what was expected.
    pub fn parse(entries: &[String]) -> Result<JointMap> {
        let n = entries.len();
        if !(1..=MAX_JOINTS).contains(&n) {
            return Err(Error::input(format!(
                "expected 1 to {MAX_JOINTS} entries, one per model joint (such as [\"j1\", \"j2\", \"j2 + j3\", \"j4\", \"j5\", \"j6\"]), found {n}"
            )));
        }
        let mut a = DMatrix::zeros(n, n);
        for (i, e) in entries.iter().enumerate() {
            let row = parse_sum(e, n).map_err(|why| {
                Error::input(format!(
                    "entry {} (`{e}`, model joint q{}): {why}",
                    i + 1,
                    i + 1
                ))
            })?;
            for (j, c) in row.iter().enumerate() {
                a[(i, j)] = *c;
            }
        }
        let inverse = a
            .clone()
            .try_inverse()
            .filter(|m| m.iter().all(|v| v.is_finite()));
        let Some(inverse) = inverse.filter(|_| a.determinant().abs() > 1e-9) else {
            return Err(Error::input(format!(
                "the map [{}] cannot be inverted: expected each model joint to come from the controller's joints one to one",
                entries.join(", ")
            )));
        };
        Ok(JointMap {
            a,
            inverse,
            text: entries.to_vec(),
        })
    }

    /// The joints it maps (its entries).
    pub fn joints(&self) -> usize {
        self.text.len()
    }

    /// Refuses the map for `robot` unless it has one entry per joint of it,
    /// naming both counts (the caller adds the key or file it came from).
    pub fn check_joints(&self, robot: &Robot) -> Result<()> {
        self.check_count(&robot.name, robot.joints.len())
    }

    /// [`JointMap::check_joints`] for robot `name` of `n` joints.
    pub(crate) fn check_count(&self, name: &str, n: usize) -> Result<()> {
        let k = self.joints();
        if n == k {
            return Ok(());
        }
        Err(Error::input(format!(
            "expected {n} entries, one per joint of robot `{name}` (controller joints j1..j{n}), found {k} ([{}])",
            self.text.join(", ")
        )))
    }

    /// The model's joints for the controller's readings `j` (one per entry:
    /// [`JointMap::check_joints`] holds the counts equal).
    pub fn to_model(&self, j: &[f64]) -> Pose {
        // nalgebra's product sums in column order for any size: a 6 × 6
        // map gives the bits the fixed-size one gave.
        let q = &self.a * DVector::from_column_slice(j);
        Pose::from_fn(q.len(), |i| q[i])
    }

    /// The controller's joints for the model's `q`.
    pub(crate) fn to_controller(&self, q: &[f64]) -> Pose {
        let j = &self.inverse * DVector::from_column_slice(q);
        Pose::from_fn(j.len(), |i| j[i])
    }

    /// The entries as written.
    pub(crate) fn entries(&self) -> &[String] {
        &self.text
    }
}

impl TryFrom<Vec<String>> for JointMap {
    type Error = String;
    fn try_from(v: Vec<String>) -> std::result::Result<Self, String> {
        JointMap::parse(&v).map_err(|e| e.to_string())
    }
}

impl From<JointMap> for Vec<String> {
    fn from(m: JointMap) -> Vec<String> {
        m.text
    }
}

/// The coefficients of `jK` (K in 1..=`n`) in a sum such as `j2 + j3`, `-0.5*j4 + j5`.
fn parse_sum(text: &str, n: usize) -> std::result::Result<Vec<f64>, String> {
    let mut row = vec![0.0; n];
    let s: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    if s.is_empty() {
        return Err(format!(
            "expected a sum of controller joints j1..j{n}, found nothing"
        ));
    }
    // Split before every sign that starts a term (not the sign of an exponent).
    let mut terms = Vec::new();
    let mut start = 0;
    let b = s.as_bytes();
    for i in 1..b.len() {
        if (b[i] == b'+' || b[i] == b'-') && !matches!(b[i - 1], b'e' | b'E' | b'*') {
            terms.push(&s[start..i]);
            start = i;
        }
    }
    terms.push(&s[start..]);
    for t in terms {
        let (sign, body) = match t.strip_prefix('-') {
            Some(r) => (-1.0, r),
            None => (1.0, t.strip_prefix('+').unwrap_or(t)),
        };
        let (coef, joint) = match body.split_once('*') {
            Some((c, j)) => (
                c.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("expected a number before `*`, found `{c}`"))?,
                j,
            ),
            None => (1.0, body),
        };
        let k = joint
            .strip_prefix('j')
            .and_then(|n| n.parse::<usize>().ok())
            .filter(|k| (1..=n).contains(k))
            .ok_or_else(|| format!("expected a controller joint j1..j{n}, found `{joint}`"))?;
        row[k - 1] += sign * coef;
    }
    Ok(row)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(e: &[&str]) -> Result<JointMap> {
        JointMap::parse(&e.iter().map(|s| s.to_string()).collect::<Vec<_>>())
    }

    #[test]
    fn the_fanuc_coupling_maps_and_inverts() {
        let m = map(&["j1", "j2", "j2 + j3", "j4", "-j5", "0.5*j6 + j1"]).unwrap();
        let j = [0.1, -0.3, 0.5, 1.0, 0.2, -0.4];
        let q = m.to_model(&j);
        assert_eq!(q[2], -0.3 + 0.5);
        assert_eq!(q[4], -0.2);
        assert!((q[5] - (-0.2 + 0.1)).abs() < 1e-15);
        let back = m.to_controller(&q);
        for (a, b) in back.iter().zip(&j) {
            assert!((a - b).abs() < 1e-14);
        }
        assert!(m.a != DMatrix::identity(6, 6));
        assert!(map(&["j1", "j2", "j3", "j4", "j5", "j6"]).unwrap().a == DMatrix::identity(6, 6));
    }

    #[test]
    fn bad_maps_are_refused_with_the_entry() {
        let e = map(&["j1", "j2", "j2 + k3", "j4", "j5", "j6"]).unwrap_err();
        assert!(e.to_string().contains("entry 3 (`j2 + k3`"), "{e}");
        let e = map(&["j1", "j1", "j3", "j4", "j5", "j6"]).unwrap_err();
        assert!(e.to_string().contains("cannot be inverted"), "{e}");
        let e = map(&[]).unwrap_err();
        assert!(e.to_string().contains("expected 1 to 12 entries"), "{e}");
        // A seven-joint map sums over j1..j7.
        let seven = ["j1", "j2", "j3", "j4", "j5", "j6", "j6 + j8"];
        let e = map(&seven).unwrap_err().to_string();
        assert!(
            e.contains("entry 7 (`j6 + j8`, model joint q7): expected a controller joint j1..j7, found `j8`"),
            "{e}"
        );
        let fr3 = Robot::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/assets/robots/fr3.toml"
        ))
        .unwrap();
        let six = map(&["j1", "j2", "j3", "j4", "j5", "j6"]).unwrap();
        let e = six.check_joints(&fr3).unwrap_err().to_string();
        assert!(
            e.contains("expected 7 entries, one per joint of robot `fr3` (controller joints j1..j7), found 6"),
            "{e}"
        );
        let seven = map(&["j1", "j2", "j3", "j4", "j5", "j6", "j6 + j7"]).unwrap();
        assert!(seven.check_joints(&fr3).is_ok());
        assert_eq!(
            seven.to_model(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.25, 0.5])[6],
            0.75
        );
    }

    /// A six-joint map gives the bits nalgebra's fixed-size 6 × 6 product
    /// and inverse give (what the map was before it took any joint count).
    #[test]
    fn a_six_joint_map_keeps_the_fixed_size_bits() {
        let m = map(&[
            "j1 - 0.3*j4",
            "0.7*j2 + j6",
            "j2 + j3 - 1.5e-1*j5",
            "j4 + j5 + j6",
            "-j5 + 0.25*j1",
            "0.5*j6 + j1 + j3",
        ])
        .unwrap();
        let a6 = nalgebra::Matrix6::from_fn(|i, j| m.a[(i, j)]);
        let inv6 = a6.try_inverse().unwrap();
        for k in 0..20 {
            let j: [f64; 6] = std::array::from_fn(|i| ((k * 6 + i) as f64 * 0.37).sin());
            let want = a6 * nalgebra::Vector6::from(j);
            let q = m.to_model(&j);
            assert!(
                q.iter()
                    .zip(want.iter())
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
            let want = inv6 * nalgebra::Vector6::from(j);
            let back = m.to_controller(&j);
            assert!(
                back.iter()
                    .zip(want.iter())
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
        }
    }
}
