//! The correction measured on the bench (`[targets]`), like for like: the
//! true robot sent to each target three times, once per model a user could
//! load, each registered on the same touch-ups
//! ([`crate::bench::registered::Registered`]), its true tool pose read
//! against the target each time.
//!
//! A target is a joint vector `q` a program taught or planned on the
//! nominal robot gives; the pose to reach is where the registered nominal
//! model puts the tool at `q`. The nominal robot is commanded at `q`; the
//! calibrated one at the angles
//! [`correct`](crate::kinematics::correct::correct) gives on its registered
//! model, within the same [`Bound`] as `wirecal correct` (past it the target
//! is refused, with the correction it would have made); the floor at the
//! angles the registered true geometry gives (no bound: it is the bench's
//! reference). The attained pose is read as a laser tracker would read it:
//! the bench's true gripper frame ([`crate::bench::VisitTruth::tool`]), so
//! the wires' own feasibility does not matter here. When the route
//! approaches its poses one-sided, so does every target visit.

use crate::bench::approach::OneSided;
use crate::bench::registered::{Models, Registered};
use crate::bench::{Bench, Infeasible, Outcome};
use crate::error::Result;
use crate::identify::Estimator;
use crate::kinematics;
use crate::kinematics::correct::{self, Bound, Corrected, Correction};
use crate::model::frame::{Frame, rotation_angle};
use crate::model::poses::Pose;
use serde::Serialize;

/// Mean, RMS and largest of a set of non-negative errors (m or rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Largest.
    pub max: f64,
}

impl Stats {
    /// The statistics of `v` (NaN for none).
    pub fn of(v: &[f64]) -> Stats {
        if v.is_empty() {
            return Stats {
                mean: f64::NAN,
                rms: f64::NAN,
                max: f64::NAN,
            };
        }
        let n = v.len() as f64;
        Stats {
            mean: v.iter().sum::<f64>() / n,
            rms: (v.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            max: v.iter().copied().fold(0.0, f64::max),
        }
    }
}

/// Tool pose errors against the targets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseStats {
    /// Position error, m.
    pub position: Stats,
    /// Orientation error (the rotation angle between the frames), rad.
    pub rotation: Stats,
}

impl PoseStats {
    /// The statistics of `(position, rotation)` errors.
    pub fn of(errors: &[(f64, f64)]) -> PoseStats {
        let p: Vec<f64> = errors.iter().map(|e| e.0).collect();
        let r: Vec<f64> = errors.iter().map(|e| e.1).collect();
        PoseStats {
            position: Stats::of(&p),
            rotation: Stats::of(&r),
        }
    }
}

/// A position and an orientation error, m and rad.
type PoseError = (f64, f64);

/// One target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetRow {
    /// The nominal joint angles, rad.
    pub q: Pose,
    /// The calibrated model's correction, made or refused.
    pub correction: Option<Correction>,
    /// Whether the correction was refused (past the bound).
    pub refused: bool,
    /// The angles the floor (the registered true geometry) commands, rad.
    pub q_floor: Option<Pose>,
    /// The true tool's position and orientation error (m, rad) with each
    /// model's command (the nominal robot's is `q`).
    pub errors: Models<Option<(f64, f64)>>,
    /// Why a figure is missing: the correction's refusal or reason, or the bench's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// The largest correction over the targets (made or refused).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Largest {
    /// Largest joint correction, rad.
    pub joint: f64,
    /// Largest tool displacement, m.
    pub tool: f64,
}

/// The outcome of the test (`targets` in `report.json`).
#[derive(Debug, Clone, Serialize)]
pub struct TargetTest {
    /// The estimator whose model corrected the targets.
    pub method: Estimator,
    /// Its calibration-set size.
    pub calibration_poses: usize,
    /// The bound past which a correction is refused.
    pub bound: Bound,
    /// Targets drawn.
    pub count: usize,
    /// Targets measured with all three models (the figures are over these).
    pub corrected: usize,
    /// Targets whose correction was refused (past the bound).
    pub refused: usize,
    /// The largest correction (made or refused), if any was computed.
    pub largest: Option<Largest>,
    /// Errors with the nominal robot, at the nominal angles.
    pub before: PoseStats,
    /// Errors with the calibrated robot, at the corrected angles.
    pub after: PoseStats,
    /// Errors with the true geometry's angles: the floor.
    pub floor: PoseStats,
    /// Every target, in order.
    pub targets: Vec<TargetRow>,
    /// Physics steps the test took.
    pub steps: u64,
}

/// The model the targets are corrected with, and where it came from.
#[derive(Debug, Clone, Copy)]
pub struct Calibration {
    /// The estimator.
    pub method: Estimator,
    /// Its calibration-set size.
    pub calibration_poses: usize,
}

/// The true tool frame after a visit of `q`, or why the robot refused it.
fn attained(
    bench: &mut Bench,
    q: &Pose,
    approach: Option<&OneSided>,
) -> Result<std::result::Result<Frame, String>> {
    let v = bench.visit_approached(q, approach)?;
    if let Outcome::Infeasible(why) = &v.outcome
        && let Some(r) = why
            .iter()
            .find(|r| matches!(r, Infeasible::JointRange { .. }))
    {
        return Ok(Err(format!("the bench refused the pose: {r}")));
    }
    Ok(Ok(v.truth.tool))
}

fn error(target: &Frame, got: &Frame) -> (f64, f64) {
    (
        (got.p - target.p).norm(),
        rotation_angle(&(target.r.transpose() * got.r)),
    )
}

/// Runs the test on `bench` (after its touch-ups): each target with the
/// nominal, the calibrated and the floor's command in turn.
pub fn measure(
    bench: &mut Bench,
    registered: &Registered,
    cal: Calibration,
    targets: &[Pose],
    bound: &Bound,
    approach: Option<&OneSided>,
) -> Result<TargetTest> {
    let steps0 = bench.steps();
    let m = &registered.models;
    let x0 = m.nominal.nominal_params();
    let mut rows = Vec::with_capacity(targets.len());
    for q in targets {
        let goal = kinematics::tool_frame(&m.nominal, &x0, q);
        let mut row = TargetRow {
            q: *q,
            correction: None,
            refused: false,
            q_floor: None,
            errors: Models {
                nominal: None,
                calibrated: None,
                floor: None,
            },
            reason: None,
        };
        let mut reasons = Vec::new();
        match attained(bench, q, approach)? {
            Ok(f) => row.errors.nominal = Some(error(&goal, &f)),
            Err(why) => reasons.push(why),
        }
        if row.errors.nominal.is_some() {
            let target = correct::Target::Joints(*q);
            match correct::correct(&m.calibrated, &m.nominal, &target, Some(bound)) {
                Corrected::Reached(c) => {
                    row.correction = Some(c);
                    match attained(bench, &c.q, approach)? {
                        Ok(f) => row.errors.calibrated = Some(error(&goal, &f)),
                        Err(why) => reasons.push(why),
                    }
                }
                Corrected::Refused(c, why) => {
                    row.correction = Some(c);
                    row.refused = true;
                    reasons.push(format!("refused: {why}"));
                }
                Corrected::Unreachable(why) => reasons.push(why),
            }
            match correct::correct(&m.floor, &m.nominal, &target, None) {
                Corrected::Reached(c) | Corrected::Refused(c, _) => {
                    row.q_floor = Some(c.q);
                    match attained(bench, &c.q, approach)? {
                        Ok(f) => row.errors.floor = Some(error(&goal, &f)),
                        Err(why) => reasons.push(format!("the floor's command: {why}")),
                    }
                }
                Corrected::Unreachable(why) => reasons.push(format!("the floor's command: {why}")),
            }
        }
        row.reason = (!reasons.is_empty()).then(|| reasons.join("; "));
        rows.push(row);
    }
    let all: Vec<Models<PoseError>> = rows
        .iter()
        .filter_map(|r| {
            Some(Models {
                nominal: r.errors.nominal?,
                calibrated: r.errors.calibrated?,
                floor: r.errors.floor?,
            })
        })
        .collect();
    let stats = |pick: &dyn Fn(&Models<PoseError>) -> PoseError| {
        PoseStats::of(&all.iter().map(pick).collect::<Vec<_>>())
    };
    let largest = rows
        .iter()
        .filter_map(|r| r.correction)
        .fold(None, |acc: Option<Largest>, c| {
            let (j, t) = acc.map_or((0.0, 0.0), |l| (l.joint, l.tool));
            Some(Largest {
                joint: j.max(c.joint),
                tool: t.max(c.tool),
            })
        });
    Ok(TargetTest {
        method: cal.method,
        calibration_poses: cal.calibration_poses,
        bound: *bound,
        count: targets.len(),
        corrected: all.len(),
        refused: rows.iter().filter(|r| r.refused).count(),
        largest,
        before: stats(&|e| e.nominal),
        after: stats(&|e| e.calibrated),
        floor: stats(&|e| e.floor),
        targets: rows,
        steps: bench.steps() - steps0,
    })
}
