//! Target correction: the joint angles at which the calibrated robot puts the
//! tool where the nominal robot would (damped least squares through
//! [`ik::solve`], joint ranges enforced), bounded so that it cannot hurt, and
//! the targets' CSV format.
//!
//! A correction is the calibrated model's answer to a small error: a
//! calibration moves joints by fractions of a degree and the tool by
//! millimetres. A larger one says the two models disagree in something else
//! (another base frame, another tool, a bad estimate), so past a [`Bound`]
//! (2° on any joint or 10 mm at the tool by default) the target is refused
//! with the correction it would have made, unless the caller forces it.
//!
//! Targets CSV: a header, then one target a row (blank lines and `#`
//! comment lines are skipped), either `q1..qN` (joint
//! angles the nominal robot is given, one per joint of the robot, rad;
//! `q1_deg…` in degrees, `q1_rad…`)
//! or `x,y,z,roll,pitch,yaw` (a tool pose in the base frame: m and rad,
//! `R = Rz(yaw)·Ry(pitch)·Rx(roll)`; `x_mm…`, `roll_deg…` likewise; a 6R
//! arm only: a tool pose names no joint angles of another arm).
//! Corrected CSV: `row,status,q1..qN,joint_deg,tool_mm,reason`, one line per
//! target, in order; `status` is `ok`, `refused` (beyond the bound: no
//! angles, `joint_deg` and `tool_mm` the correction it would have made) or
//! `unreachable` (no angles; `reason` says why: outside a joint range, or
//! no solution / a singularity). `joint_deg` is the largest joint
//! correction, `tool_mm` how far it moves the tool on the calibrated model.
//!
//! A bounded correction is the exact one where it turns no joint by more
//! than a quarter of the bound (0.5° of the default 2°). Past that, or where
//! no exact one exists, it is the damped one (singularity-robust least
//! squares): the joint angles that minimise the tool's error plus a cost on
//! joint motion, the position first (1 mm weighed as 100 mrad) and 1° of
//! joint motion as 5.2 mrad of tool rotation. Near a wrist singularity the
//! exact correction turns the wrist by degrees for a few mrad of tool
//! rotation, which a calibration knows no better than that (the default
//! export's wrist axes have σ of 1.2–1.4 mrad); the damped one corrects the
//! position and leaves that rotation, its row `ok` with `reason` saying what
//! it leaves. Where the damped correction is past the bound or leaves a
//! joint range, the exact one is tried; a forced correction is the exact one
//! where it exists.
//!
//! An arm of another joint count than six (a redundant arm of seven, one
//! of five) is corrected by [`least_correction`]: the least joint motion
//! from the target's angles that puts the tool where the nominal robot
//! does, so that a redundant arm's self-motion does not drift; the same
//! bound refuses it, and no correction is damped.

use crate::csv_file::{self, records};
use crate::error::{Error, Result};
use crate::kinematics::{self, ik};
use crate::model::Model;
use crate::model::frame::{Frame, rotation_angle};
use crate::model::poses::Pose;
use crate::model::robot::JOINTS;
use nalgebra::DVector;
use serde::Serialize;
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

/// Reads a targets CSV (see the module doc) for a robot of `joints` joints,
/// each target with the line it is on; errors name the file, the line and
/// the column (a row of the wrong length: both counts).
pub fn read_targets(path: &Path, text: &str, joints: usize) -> Result<Vec<(usize, Target)>> {
    let mut rows = records(path, text);
    let (hline, header): (usize, Vec<String>) = match rows.next() {
        Some(first) => {
            let (line, r) = first?;
            (line, r.iter().map(str::to_string).collect())
        }
        None => (1, Vec::new()),
    };
    let n = joints;
    let joints: Vec<String> = (1..=n).map(|j| format!("q{j}")).collect();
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
    if n != JOINTS && !is_joints {
        return Err(Error::at(
            path,
            format!("line {hline}"),
            format!(
                "expected the header `{}` (rad; or q1_deg…, q1_rad…), one angle per joint of the robot's {n}, found `{}` (a tool pose names no joint angles of an arm of {n} joints, and its correction is the least from the angles it is given)",
                joints.join(","),
                header.join(",")
            ),
        ));
    }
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
        if rec.len() != names.len() {
            return Err(Error::at(
                path,
                format!("line {line}"),
                format!("expected {} values, found {}", names.len(), rec.len()),
            ));
        }
        let mut v = Pose::zeros(names.len());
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

/// The largest correction made without being forced: past it a target is
/// refused ([`Corrected::Refused`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bound {
    /// On any joint, rad.
    pub joint: f64,
    /// At the tool (the tool centre point's displacement), m.
    pub tool: f64,
}

impl Default for Bound {
    /// 2° on any joint, 10 mm at the tool.
    fn default() -> Self {
        Bound {
            joint: 2f64.to_radians(),
            tool: 10e-3,
        }
    }
}

impl Bound {
    /// The bound of `joint_deg` degrees and `tool_mm` millimetres, each
    /// positive and finite (an error placed at `max_joint_deg` or `max_tool_mm`).
    pub fn from_user(joint_deg: f64, tool_mm: f64) -> Result<Bound> {
        for (place, v) in [("max_joint_deg", joint_deg), ("max_tool_mm", tool_mm)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(
                    Error::input(format!("expected a positive bound, found {v}")).with_place(place),
                );
            }
        }
        Ok(Bound {
            joint: joint_deg.to_radians(),
            tool: tool_mm * 1e-3,
        })
    }

    /// Why `c` is beyond the bound, if it is.
    pub(crate) fn exceeded(&self, c: &Correction, model: &Model) -> Option<String> {
        let joint = c.joint > self.joint;
        let tool = c.tool > self.tool;
        (joint || tool).then(|| {
            format!(
                "the correction would turn joint {} by {:.3}° and move the tool by {:.3} mm, beyond the bound of {}° on any joint and {} mm at the tool: more than a calibration corrects: the calibrated and the nominal robot disagree in something else (another base frame or tool, a poor estimate), or the target is near a wrist singularity, where a small turn of the tool needs a large one of the wrist",
                model.robot.joints[c.worst_joint].name,
                c.joint.to_degrees(),
                c.tool * 1e3,
                self.joint.to_degrees(),
                self.tool * 1e3
            )
        })
    }
}

/// What a correction changed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Correction {
    /// The corrected joint angles, rad.
    pub q: Pose,
    /// The largest change of a joint angle from the target's (nominal) angles, rad.
    pub joint: f64,
    /// The joint it is on (0-based).
    pub worst_joint: usize,
    /// How far the correction moves the tool centre point on the calibrated model, m.
    pub tool: f64,
    /// How far it turns the tool on the calibrated model, rad.
    pub tool_rotation: f64,
    /// The tool's error left against the nominal pose, m and rad: zero for
    /// an exact correction, the rest of a damped one (near a singularity).
    pub left: [f64; 2],
}

impl Correction {
    /// What a damped correction leaves, in words; `None` for an exact one
    /// (to a micrometre and a microradian).
    pub fn damped(&self) -> Option<String> {
        let [p, r] = self.left;
        (p > 1e-6 || r > 1e-6).then(|| {
            format!(
                "damped: the tool is left {:.3} mm and {:.3} mrad off the nominal pose (the rest needs a large turn of the wrist)",
                p * 1e3,
                r * 1e3
            )
        })
    }
}

/// The outcome for one target.
#[derive(Debug, Clone, PartialEq)]
pub enum Corrected {
    /// The joint angles to command, and what they change.
    Reached(Correction),
    /// Beyond the bound: the correction it would make, and why it is refused.
    Refused(Correction, String),
    /// Why no joint angles within the ranges reach it.
    Unreachable(String),
}

impl Corrected {
    /// The correction made or refused, if there is one.
    pub fn correction(&self) -> Option<&Correction> {
        match self {
            Corrected::Reached(c) | Corrected::Refused(c, _) => Some(c),
            Corrected::Unreachable(_) => None,
        }
    }
}

/// Moves each angle by whole turns into its range when it can.
fn wrap_into(q: &Pose, ranges: &[(f64, f64)]) -> Pose {
    let tau = std::f64::consts::TAU;
    Pose::from_fn(q.len(), |j| {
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
/// corrected angles back (the bound is on the model's joints); without a
/// map, [`correct`] itself.
pub fn correct_controller(
    calibrated: &Model,
    nominal: &Model,
    target: &Target,
    bound: Option<&Bound>,
) -> Corrected {
    let Some(map) = &calibrated.robot.joint_map else {
        return correct(calibrated, nominal, target, bound);
    };
    let target = match target {
        Target::Joints(j) => Target::Joints(map.to_model(j)),
        t => t.clone(),
    };
    let back = |c: Correction| Correction {
        q: map.to_controller(&c.q),
        ..c
    };
    match correct(calibrated, nominal, &target, bound) {
        Corrected::Reached(c) => Corrected::Reached(back(c)),
        Corrected::Refused(c, why) => Corrected::Refused(back(c), why),
        other => other,
    }
}

/// The corrected joint angles for `target`: the nominal model's tool pose (for
/// joint targets) reached by the calibrated model, seeded at the nominal
/// angles (for a pose target, at the nominal model's solution from the middle
/// of the ranges), refused past `bound` (`None`: forced, never refused). An
/// arm of other than six joints gets the least correction (the module doc).
pub fn correct(
    calibrated: &Model,
    nominal: &Model,
    target: &Target,
    bound: Option<&Bound>,
) -> Corrected {
    if calibrated.n_joints() != JOINTS || nominal.n_joints() != JOINTS {
        return correct_least(calibrated, nominal, target, bound);
    }
    let ranges = calibrated.robot.ranges();
    let x0 = nominal.nominal_params();
    let (goal, seed) = match target {
        Target::Joints(q) => (kinematics::tool_frame(nominal, &x0, q), *q),
        Target::Tool(f) => {
            let mid = Pose::from_fn(ranges.len(), |j| (ranges[j].0 + ranges[j].1) / 2.0);
            // The angles the nominal robot would be given: what is corrected.
            match ik::solve(nominal, &x0, f, &mid, &ik::IkOptions::default()) {
                Ok(q) => (*f, wrap_into(&q, &ranges)),
                Err(e) => {
                    return Corrected::Unreachable(format!(
                        "the nominal robot reaches no joint angles there: {}",
                        e.message()
                    ));
                }
            }
        }
    };
    let x: DVector<f64> = calibrated.nominal_params();
    let in_range = |q: &Pose| -> std::result::Result<(), String> {
        match (0..JOINTS).find(|&j| !(ranges[j].0..=ranges[j].1).contains(&q[j])) {
            Some(j) => Err(format!(
                "joint {} would be at {:.3}°, outside its range [{:.3}°, {:.3}°]",
                calibrated.robot.joints[j].name,
                q[j].to_degrees(),
                ranges[j].0.to_degrees(),
                ranges[j].1.to_degrees()
            )),
            None => Ok(()),
        }
    };
    let exact = ik::solve(calibrated, &x, &goal, &seed, &ik::IkOptions::default())
        .map_err(|e| e.message().to_string())
        .map(|q| wrap_into(&q, &ranges))
        .and_then(|q| {
            in_range(&q)?;
            // A solution at a singularity is one the controller cannot track.
            let sv = crate::linalg::singular_values(kinematics::pose_joint_jacobian(
                calibrated, &x, &q,
            ))
            .ok_or("the Jacobian at the solution is not finite")?;
            let (smax, smin) = (sv.max(), sv.min());
            if smin < 1e-9 * smax.max(1.0) {
                return Err(format!(
                    "the solution lies at a singularity (Jacobian singular values {smin:.1e} to {smax:.1e})"
                ));
            }
            Ok(q)
        })
        .map(|q| correction(calibrated, &x, &goal, &seed, q));
    let refusal = |c: &Correction| bound.and_then(|b| b.exceeded(c, calibrated));
    let small = |c: &Correction| bound.is_some_and(|b| c.joint <= b.joint / 4.0);
    // The exact correction, forced or small and within the bound, is the
    // answer: no damped solve is needed.
    if let Ok(c) = &exact
        && (bound.is_none() || small(c))
        && refusal(c).is_none()
    {
        return Corrected::Reached(*c);
    }
    let q = wrap_into(&damped(calibrated, &x, &goal, &seed), &ranges);
    let damped = in_range(&q)
        .ok()
        .map(|()| correction(calibrated, &x, &goal, &seed, q));
    // Bounded, the exact correction where it turns no joint by more than a
    // quarter of the bound (0.5° of the default 2°), else the damped one: near
    // a wrist singularity the exact one turns the wrist by degrees for a few
    // mrad of tool rotation, which a calibration knows no better than that.
    // Forced, the exact one first.
    let first = match (&exact, bound) {
        (Ok(c), Some(_)) if !small(c) => [damped, exact.clone().ok()],
        _ => [exact.clone().ok(), damped],
    };
    if let Some(c) = first.iter().flatten().find(|c| refusal(c).is_none()) {
        return Corrected::Reached(*c);
    }
    match (exact, damped) {
        (Ok(c), _) | (Err(_), Some(c)) => {
            let why = refusal(&c).unwrap_or_default();
            Corrected::Refused(c, why)
        }
        (Err(why), None) => Corrected::Unreachable(why),
    }
}

/// [`correct`] for an arm of other than six joints: [`least_correction`],
/// refused past `bound`; a tool pose target is unreachable (it names no
/// joint angles to correct from).
fn correct_least(
    calibrated: &Model,
    nominal: &Model,
    target: &Target,
    bound: Option<&Bound>,
) -> Corrected {
    let Target::Joints(q) = target else {
        return Corrected::Unreachable(format!(
            "a tool pose names no joint angles of `{}` ({} joints), and its correction is the least from the angles the nominal robot is given: give them (q1..q{})",
            calibrated.robot.name,
            calibrated.n_joints(),
            calibrated.n_joints()
        ));
    };
    let corrected = match least_correction(calibrated, nominal, q) {
        Ok(v) => Pose::from_fn(v.len(), |j| v[j]),
        Err(e) => return Corrected::Unreachable(e.message().to_string()),
    };
    let goal = kinematics::tool_frame(nominal, &nominal.nominal_params(), q);
    let c = correction(
        calibrated,
        &calibrated.nominal_params(),
        &goal,
        q,
        corrected,
    );
    match bound.and_then(|b| b.exceeded(&c, calibrated)) {
        Some(why) => Corrected::Refused(c, why),
        None => Corrected::Reached(c),
    }
}

/// What a joint's turn costs in a damped correction against the tool's
/// rotation error, m per rad (a rotation error θ counts as θ·0.1 m): 1° of
/// joint motion weighs as 5.2 mrad of tool rotation, so a rotation only a
/// large wrist turn reaches is left. Against the position (×[`POSITION`])
/// the cost is a few parts in 10⁵ of a well-conditioned arm's: the position
/// is corrected to the micrometre.
const JOINT_COST: f64 = 3e-2;

/// How much more a damped correction weighs the tool's position than its
/// rotation (1 mm as 100 mrad): the position is corrected to micrometres.
const POSITION: f64 = 10.0;

/// The joint angles minimising `|w·e(q)|² + JOINT_COST²·|q − seed|²`, `e`
/// the calibrated tool's pose error against `goal` (position weighed by
/// [`POSITION`], rotation by 0.1 m), by Levenberg–Marquardt steps from `seed`.
fn damped(model: &Model, x: &DVector<f64>, goal: &Frame, seed: &Pose) -> Pose {
    use nalgebra::{Matrix6, Vector6};
    let scale = ik::IkOptions::default().scale;
    let w = Vector6::new(POSITION, POSITION, POSITION, scale, scale, scale);
    let mu2 = JOINT_COST * JOINT_COST;
    let residual =
        |q: &Pose| ik::pose_error(goal, &kinematics::tool_frame(model, x, q)).component_mul(&w);
    let off = |q: &Pose| Vector6::from_fn(|k, _| q[k] - seed[k]);
    let cost = |e: &Vector6<f64>, q: &Pose| e.norm_squared() + mu2 * off(q).norm_squared();
    let mut q = *seed;
    let mut e = residual(&q);
    let mut c = cost(&e, &q);
    let mut lambda = 1e-6;
    for _ in 0..100 {
        let jd = kinematics::pose_joint_jacobian(model, x, &q);
        let j = Matrix6::from_fn(|r, k| w[r] * jd[(r, k)]);
        let g = j.transpose() * e - off(&q) * mu2;
        let jtj = j.transpose() * j + Matrix6::identity() * mu2;
        let mut stepped = None;
        for _ in 0..20 {
            let a = jtj + Matrix6::identity() * lambda;
            if let Some(step) = a.cholesky().map(|ch| ch.solve(&g)) {
                let trial = Pose::from_fn(JOINTS, |k| q[k] + step[k]);
                let et = residual(&trial);
                let ct = cost(&et, &trial);
                if ct < c {
                    stepped = Some((trial, et, ct, step.norm()));
                    break;
                }
            }
            lambda *= 10.0;
        }
        let Some((trial, et, ct, size)) = stepped else {
            break;
        };
        (q, e, c) = (trial, et, ct);
        lambda = (lambda * 0.1).max(1e-12);
        if size < 1e-12 {
            break;
        }
    }
    q
}

/// What commanding `q` instead of `seed` changes on the calibrated model,
/// and the tool's error it leaves against `goal`.
fn correction(model: &Model, x: &DVector<f64>, goal: &Frame, seed: &Pose, q: Pose) -> Correction {
    let (from, to) = (
        kinematics::tool_frame(model, x, seed),
        kinematics::tool_frame(model, x, &q),
    );
    // By the shorter way round: a target given a turn off its range is the same target.
    let turned = Pose::from_fn(q.len(), |j| {
        let d = (q[j] - seed[j]).rem_euclid(std::f64::consts::TAU);
        d.min(std::f64::consts::TAU - d)
    });
    let worst_joint = (0..q.len())
        .max_by(|&a, &b| turned[a].total_cmp(&turned[b]))
        .unwrap_or(0);
    let e = ik::pose_error(goal, &to);
    Correction {
        q,
        joint: turned[worst_joint],
        worst_joint,
        tool: (to.p - from.p).norm(),
        tool_rotation: rotation_angle(&(from.r.transpose() * to.r)),
        left: [e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm()],
    }
}

/// The least joint correction, for an arm of any joint count: the angles
/// `target + dq` at which the calibrated robot puts its tool where the
/// nominal robot does at `target`, `dq` the shortest (Euclidean, rad) of all
/// that do. A redundant arm (more than six joints) reaches the tool's pose
/// along a curve of angles (its self-motion); the least correction is the
/// point of that curve nearest the target's angles, so that correcting never
/// drifts along it. Its condition (Lagrange's): `dq` lies in the row space of
/// the calibrated pose Jacobian `J` at the solution. The iteration
/// `dq ← J⁺·(e + J·dq)` (`e` the tool's pose error left, `J⁺` the
/// pseudo-inverse) has exactly those fixed points, and from `dq = 0` it meets
/// the nearest one: a calibration's corrections are fractions of a degree,
/// where the curve is all but straight. For six joints it is the exact
/// correction. Unbounded and without the damping of [`correct`]; a joint
/// left outside its range, a singular Jacobian or no convergence is an error.
pub fn least_correction(calibrated: &Model, nominal: &Model, target: &[f64]) -> Result<Vec<f64>> {
    let n = calibrated.n_joints();
    if target.len() != n || nominal.n_joints() != n {
        return Err(Error::input(format!(
            "a target of {} joint angles for `{}` ({n} joints) against `{}` ({} joints): expected one angle per joint of both",
            target.len(),
            calibrated.robot.name,
            nominal.robot.name,
            nominal.n_joints()
        )));
    }
    let (x, x0) = (calibrated.nominal_params(), nominal.nominal_params());
    let goal = kinematics::tool_frame(nominal, &x0, target);
    let at = |dq: &DVector<f64>| -> Vec<f64> { (0..n).map(|j| target[j] + dq[j]).collect() };
    let mut dq = DVector::zeros(n);
    for _ in 0..50 {
        let q = at(&dq);
        let e = ik::pose_error(&goal, &kinematics::tool_frame(calibrated, &x, &q));
        let jac = kinematics::pose_joint_jacobian(calibrated, &x, &q);
        let svd = crate::linalg::svd(jac.clone(), true, true).ok_or_else(|| {
            Error::infeasible(format!(
                "the correction of robot `{}`: its joint Jacobian is not finite at the target",
                calibrated.robot.name
            ))
        })?;
        let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
        if smin < 1e-9 * smax.max(1.0) {
            return Err(Error::infeasible(format!(
                "the correction of robot `{}` meets a singularity (Jacobian singular values {smin:.1e} to {smax:.1e})",
                calibrated.robot.name
            )));
        }
        let rhs = DVector::from_column_slice(e.as_slice()) + &jac * &dq;
        let next = svd
            .solve(&rhs, 0.0)
            .map_err(|why| Error::infeasible(format!("the least correction: {why}")))?;
        let moved = (&next - &dq).amax();
        dq = next;
        if moved < 1e-15 {
            break;
        }
    }
    let q = at(&dq);
    let e = ik::pose_error(&goal, &kinematics::tool_frame(calibrated, &x, &q));
    let (dp, dr) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
    let options = ik::IkOptions::default();
    let reached = dp < options.position_tol && dr < options.rotation_tol;
    if !reached {
        return Err(Error::infeasible(format!(
            "the least correction of robot `{}` did not converge ({dp:.3e} m, {dr:.3e} rad left)",
            calibrated.robot.name
        )));
    }
    if let Some(j) = (0..n).find(|&j| {
        let (lo, hi) = calibrated.robot.joints[j].range;
        !(lo..=hi).contains(&q[j])
    }) {
        let (lo, hi) = calibrated.robot.joints[j].range;
        return Err(Error::infeasible(format!(
            "joint {} would be at {:.3}°, outside its range [{:.3}°, {:.3}°]",
            calibrated.robot.joints[j].name,
            q[j].to_degrees(),
            lo.to_degrees(),
            hi.to_degrees()
        )));
    }
    Ok(q)
}

/// What `wirecal correct` says of `results` (those of the targets `list`,
/// each with its line), one sentence a line: each target refused or
/// unreachable, then the count and the largest correction made.
pub fn summary(results: &[Corrected], list: &[(usize, Target)], model: &Model) -> Vec<String> {
    let mut out = Vec::new();
    for (i, (r, (line, _))) in results.iter().zip(list).enumerate() {
        match r {
            Corrected::Unreachable(why) => {
                out.push(format!(
                    "target {} (line {line}): unreachable: {why}",
                    i + 1
                ));
            }
            Corrected::Refused(_, why) => {
                out.push(format!(
                    "target {} (line {line}): refused (--force to correct it anyway): {why}",
                    i + 1
                ));
            }
            Corrected::Reached(_) => {}
        }
    }
    let count = |f: fn(&Corrected) -> bool| results.iter().filter(|r| f(r)).count();
    let made: Vec<(usize, &Correction)> = results
        .iter()
        .enumerate()
        .filter_map(|(i, r)| match r {
            Corrected::Reached(c) => Some((i + 1, c)),
            _ => None,
        })
        .collect();
    let largest = |f: fn(&Correction) -> f64| {
        made.iter()
            .max_by(|a, b| f(a.1).total_cmp(&f(b.1)))
            .copied()
    };
    let sizes = match (largest(|c| c.joint), largest(|c| c.tool)) {
        (Some((i, j)), Some((k, t))) => format!(
            "; the largest correction made turns joint {} by {:.3}° (target {i}) and moves the tool by {:.3} mm (target {k})",
            model.robot.joints[j.worst_joint].name,
            j.joint.to_degrees(),
            t.tool * 1e3
        ),
        _ => String::new(),
    };
    // What the damped corrections leave, each row's `reason` saying its own.
    let damped = made.iter().filter(|(_, c)| c.damped().is_some()).count();
    let left = match largest(|c| c.left[1]) {
        Some((i, c)) if damped > 0 => format!(
            "; {damped} damped, leaving the tool up to {:.3} mrad off the nominal pose (target {i}; each row's reason says what it leaves)",
            c.left[1] * 1e3
        ),
        _ => String::new(),
    };
    out.push(format!(
        "corrected {} of {} targets ({} refused, {} unreachable){sizes}{left}",
        made.len(),
        results.len(),
        count(|r| matches!(r, Corrected::Refused(..))),
        count(|r| matches!(r, Corrected::Unreachable(_))),
    ));
    out
}

/// The corrected CSV (see the module doc) for a robot of `joints` joints.
pub fn write_corrected(results: &[Corrected], joints: usize) -> String {
    let names: Vec<String> = (1..=joints).map(|j| format!("q{j}")).collect();
    let mut s = format!("row,status,{},joint_deg,tool_mm,reason\n", names.join(","));
    // No angles: an empty field for each joint.
    let none = ",".repeat(joints);
    let size = |c: &Correction| format!("{:?},{:?}", c.joint.to_degrees(), c.tool * 1e3);
    let quote = |why: &str| format!("\"{}\"", why.replace('"', "'"));
    for (i, r) in results.iter().enumerate() {
        match r {
            Corrected::Reached(c) => {
                let qs: Vec<String> = c.q.iter().map(|v| format!("{v:?}")).collect();
                let why = c.damped().map_or(String::new(), |w| quote(&w));
                let _ = writeln!(s, "{},ok,{},{},{why}", i + 1, qs.join(","), size(c));
            }
            Corrected::Refused(c, why) => {
                let _ = writeln!(s, "{},refused{none},{},{}", i + 1, size(c), quote(why));
            }
            Corrected::Unreachable(why) => {
                let _ = writeln!(s, "{},unreachable{none},,,{}", i + 1, quote(why));
            }
        }
    }
    s
}
