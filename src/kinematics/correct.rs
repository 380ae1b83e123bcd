//! Target correction: the joint angles at which the calibrated robot puts the
//! tool where the nominal robot would (damped least squares through
//! [`ik::solve`], joint ranges enforced), and the targets' CSV format.
//!
//! Targets CSV: a header, then one target a row (blank lines and `#`
//! comment lines are skipped), either `q1..q6` (joint
//! angles the nominal robot is given, rad; `q1_deg…` in degrees, `q1_rad…`)
//! or `x,y,z,roll,pitch,yaw` (a tool pose in the base frame: m and rad,
//! `R = Rz(yaw)·Ry(pitch)·Rx(roll)`; `x_mm…`, `roll_deg…` likewise).
//! Corrected CSV: `row,status,q1..q6,reason`, one line per target, in order;
//! `status` is `ok` or `unreachable` (then the angles are empty and `reason`
//! says why: outside a joint range, or no solution / a singularity).

use crate::csv_file::{self, records};
use crate::error::{Error, Result};
use crate::kinematics::{self, ik};
use crate::model::Model;
use crate::model::frame::Frame;
use crate::model::poses::Pose;
use crate::model::robot::JOINTS;
use nalgebra::DVector;
use std::fmt::Write as _;
use std::path::Path;

/// One target to reach.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// Joint angles the nominal robot is commanded with, rad.
    Joints(Pose),
    /// A tool pose in the base frame.
    Tool(Frame),
}

/// Reads a targets CSV (see the module doc), each target with the line it is
/// on; errors name the file, the line and the column.
pub fn read_targets(path: &Path, text: &str) -> Result<Vec<(usize, Target)>> {
    let mut rows = records(path, text);
    let (hline, header): (usize, Vec<String>) = match rows.next() {
        Some(first) => {
            let (line, r) = first?;
            (line, r.iter().map(str::to_string).collect())
        }
        None => (1, Vec::new()),
    };
    let joints = ["q1", "q2", "q3", "q4", "q5", "q6"];
    let pose = ["x", "y", "z", "roll", "pitch", "yaw"];
    // Each column's name and its factor to SI: a `_rad`/`_deg`, `_m`/`_mm`
    // suffix, or none (SI, as this format has always been read).
    let split: Vec<(&str, Option<csv_file::Unit>)> =
        header.iter().map(|h| csv_file::split_unit(h)).collect();
    let names: Vec<&str> = split.iter().map(|(n, _)| *n).collect();
    let is_joints = names == joints;
    let units_fit = split.iter().enumerate().all(|(k, (_, u))| match u {
        None => true,
        Some(u) => u.is_angle() == (is_joints || k >= 3),
    });
    if (!is_joints && names != pose) || !units_fit {
        return Err(Error::at(
            path,
            format!("line {hline}"),
            format!(
                "expected the header `{}` (rad; or q1_deg…, q1_rad…) or `{}` (m, rad; or x_mm…, roll_deg…), found `{}`",
                joints.join(","),
                pose.join(","),
                header.join(",")
            ),
        ));
    }
    let factor: Vec<f64> = split
        .iter()
        .map(|(_, u)| u.map_or(1.0, csv_file::Unit::to_si))
        .collect();
    let mut out = Vec::new();
    for row in rows {
        let (line, rec) = row?;
        if rec.len() != 6 {
            return Err(Error::at(
                path,
                format!("line {line}"),
                format!("expected 6 values, found {}", rec.len()),
            ));
        }
        let mut v = [0.0; 6];
        for (k, field) in rec.iter().enumerate() {
            let place = format!("line {line}, column {}", header[k]);
            v[k] = csv_file::number(path, place, field, "a finite number")? * factor[k];
        }
        out.push((
            line,
            if is_joints {
                Target::Joints(v)
            } else {
                Target::Tool(Frame::from_xyz_rpy([v[0], v[1], v[2]], [v[3], v[4], v[5]]))
            },
        ));
    }
    Ok(out)
}

/// The outcome for one target.
#[derive(Debug, Clone, PartialEq)]
pub enum Corrected {
    /// The joint angles to command.
    Reached(Pose),
    /// Why no joint angles within the ranges reach it.
    Unreachable(String),
}

/// Moves each angle by whole turns into its range when it can.
fn wrap_into(q: &Pose, ranges: &[(f64, f64); JOINTS]) -> Pose {
    let tau = std::f64::consts::TAU;
    std::array::from_fn(|j| {
        let (lo, hi) = ranges[j];
        let mut a = q[j];
        while a > hi && a - tau >= lo {
            a -= tau;
        }
        while a < lo && a + tau <= hi {
            a += tau;
        }
        a
    })
}

/// [`correct`] for a controller whose joints couple: the calibrated robot's
/// joint map ([`crate::model::joint_map::JointMap`], recorded in its TOML)
/// takes a joint target from the controller's joints to the model's, and the
/// corrected angles back; without a map, [`correct`] itself.
pub fn correct_controller(calibrated: &Model, nominal: &Model, target: &Target) -> Corrected {
    let Some(map) = &calibrated.robot.joint_map else {
        return correct(calibrated, nominal, target);
    };
    let target = match target {
        Target::Joints(j) => Target::Joints(map.to_model(j)),
        t => t.clone(),
    };
    match correct(calibrated, nominal, &target) {
        Corrected::Reached(q) => Corrected::Reached(map.to_controller(&q)),
        other => other,
    }
}

/// The corrected joint angles for `target`: the nominal model's tool pose (for
/// joint targets) reached by the calibrated model, seeded at the nominal
/// angles (or, for a pose target, at the middle of the ranges).
pub fn correct(calibrated: &Model, nominal: &Model, target: &Target) -> Corrected {
    let ranges = calibrated.robot.ranges();
    let (goal, seed) = match target {
        Target::Joints(q) => (
            kinematics::tool_frame(nominal, &nominal.nominal_params(), q),
            *q,
        ),
        Target::Tool(f) => (
            *f,
            std::array::from_fn(|j| (ranges[j].0 + ranges[j].1) / 2.0),
        ),
    };
    let x: DVector<f64> = calibrated.nominal_params();
    let q = match ik::solve(calibrated, &x, &goal, &seed, &ik::IkOptions::default()) {
        Ok(q) => wrap_into(&q, &ranges),
        Err(e) => return Corrected::Unreachable(e.message().to_string()),
    };
    if let Some(j) = (0..JOINTS).find(|&j| !(ranges[j].0..=ranges[j].1).contains(&q[j])) {
        return Corrected::Unreachable(format!(
            "joint {} would be at {:.3}°, outside its range [{:.3}°, {:.3}°]",
            calibrated.robot.joints[j].name,
            q[j].to_degrees(),
            ranges[j].0.to_degrees(),
            ranges[j].1.to_degrees()
        ));
    }
    // A solution at a singularity is one the controller cannot track.
    let jac = kinematics::pose_joint_jacobian(calibrated, &x, &q);
    let sv = jac.singular_values();
    let (smax, smin) = (sv.max(), sv.min());
    if smin < 1e-9 * smax.max(1.0) {
        return Corrected::Unreachable(format!(
            "the solution lies at a singularity (Jacobian singular values {smin:.1e} to {smax:.1e})"
        ));
    }
    Corrected::Reached(q)
}

/// The corrected CSV (see the module doc).
pub fn write_corrected(results: &[Corrected]) -> String {
    let mut s = String::from("row,status,q1,q2,q3,q4,q5,q6,reason\n");
    for (i, r) in results.iter().enumerate() {
        match r {
            Corrected::Reached(q) => {
                let qs: Vec<String> = q.iter().map(|v| format!("{v:?}")).collect();
                let _ = writeln!(s, "{},ok,{},", i + 1, qs.join(","));
            }
            Corrected::Unreachable(why) => {
                let why = why.replace('"', "'");
                let _ = writeln!(s, "{},unreachable,,,,,,,\"{why}\"", i + 1);
            }
        }
    }
    s
}
