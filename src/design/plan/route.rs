//! The route a calibration cell drives through a pose list: planned on the
//! nominal model so that no wire touches a link or another wire on the way
//! ([`NominalRig::check_move`]), as a real cell plans its visits before it
//! runs them; the bench then drives the route and judges it on the truth.
//!
//! At each step the first remaining pose, in list order, whose straight
//! joint path from the current pose is clear; when none is, the first
//! remaining pose through the home pose (a detour). Home is where the wires
//! are hooked on, untangled: a pose whose path from home is clear is reached
//! by the detour as from home, and the way back home is the same path
//! reversed (the minimum-jerk profile is symmetric in time, so the checked
//! instants and the crossing test are the same). A pose whose path from
//! home clashes cannot be reached with untangled wires along a straight
//! joint path at all: it is refused before the run, with the clash.
//!
//! A route's poses can also be drawn so that none is refused
//! ([`reachable`]): candidates kept while their path from home is clear.
//!
//! With a one-sided approach ([`OneSided`]) every pose is driven to through
//! its pre-pose, the last via of its step: a move is clear when both its
//! legs are, from where the robot is to the pre-pose and from there to the
//! pose.

use super::feasible::NominalRig;
use crate::bench::Infeasible;
use crate::bench::approach::OneSided;
use crate::model::poses::Pose;
use rayon::prelude::*;

/// One step of a route.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Drive to pose `pose` of the list through the `via` poses (empty for
    /// the direct move; home for a detour; the pre-pose last with a
    /// one-sided approach).
    Drive {
        /// Index in the pose list.
        pose: usize,
        /// Poses moved through on the way, in turn.
        via: Vec<Pose>,
        /// Whether the move goes through home (no move from the pose
        /// before was clear).
        detour: bool,
    },
    /// Pose `pose` is not visited, for these reasons
    /// ([`Infeasible::Unreachable`], one per clash of its path from home).
    Refuse {
        /// Index in the pose list.
        pose: usize,
        /// Why.
        reasons: Vec<Infeasible>,
    },
}

/// A planned route: every pose of the list once, driven or refused.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Route {
    /// The steps in the order they are taken.
    pub steps: Vec<Step>,
}

impl Route {
    /// Poses refused before the run (their path from home clashes).
    pub fn refused(&self) -> usize {
        self.steps
            .iter()
            .filter(|s| matches!(s, Step::Refuse { .. }))
            .count()
    }

    /// Poses reached through home.
    pub fn detours(&self) -> usize {
        self.steps
            .iter()
            .filter(|s| matches!(s, Step::Drive { detour: true, .. }))
            .count()
    }

    /// Poses driven to out of list order: not the first of those still to
    /// be driven to.
    pub fn reordered(&self) -> usize {
        let mut left: Vec<usize> = self.driven().collect();
        left.sort_unstable();
        let mut reordered = 0;
        for pose in self.driven() {
            let k = left.iter().position(|&i| i == pose).unwrap_or(0);
            reordered += usize::from(k > 0);
            left.remove(k);
        }
        reordered
    }

    fn driven(&self) -> impl Iterator<Item = usize> + '_ {
        self.steps.iter().filter_map(|s| match s {
            Step::Drive { pose, .. } => Some(*pose),
            Step::Refuse { .. } => None,
        })
    }
}

/// What stands in the way of the move from `from` onto `q` on `rig`
/// (empty if it is clear): the straight joint path, or with `approach` its
/// two legs through the pre-pose of `q`.
pub(crate) fn check_approach(
    rig: &NominalRig,
    from: &Pose,
    q: &Pose,
    approach: Option<&OneSided>,
) -> Vec<Infeasible> {
    match approach {
        None => rig.check_move(from, q),
        Some(a) => {
            let pre = a.pre_pose(q, rig.ranges());
            let mut clash = rig.check_move(from, &pre);
            if clash.is_empty() {
                clash = rig.check_move(&pre, q);
            }
            clash
        }
    }
}

/// The via poses of a move onto `q`: `through` (home for a detour, or
/// none), then its pre-pose with a one-sided `approach`.
fn vias(
    rig: &NominalRig,
    through: Option<&Pose>,
    q: &Pose,
    approach: Option<&OneSided>,
) -> Vec<Pose> {
    through
        .copied()
        .into_iter()
        .chain(approach.map(|a| a.pre_pose(q, rig.ranges())))
        .collect()
}

/// The route through `poses` from `start`, the robot's pose before the
/// first move, on `rig`'s nominal model with home `home`, each pose
/// approached as `approach` says. Refusals come first in the steps (they
/// are decided before the run), in list order. If the rig does not check
/// moves ([`NominalRig::check_move`] finds nothing), the route is the list
/// in order, every move direct (through its pre-pose with `approach`).
pub fn plan(
    rig: &NominalRig,
    home: &Pose,
    start: &Pose,
    poses: &[Pose],
    approach: Option<&OneSided>,
) -> Route {
    let mut route = Route::default();
    let mut left = Vec::with_capacity(poses.len());
    for (i, q) in poses.iter().enumerate() {
        let clash = check_approach(rig, home, q, approach);
        if clash.is_empty() {
            left.push(i);
        } else {
            route.steps.push(Step::Refuse {
                pose: i,
                reasons: clash
                    .into_iter()
                    .map(|c| Infeasible::Unreachable { clash: Box::new(c) })
                    .collect(),
            });
        }
    }
    let mut at = *start;
    while !left.is_empty() {
        let pick = left
            .iter()
            .position(|&i| check_approach(rig, &at, &poses[i], approach).is_empty());
        // None clear: the first through home.
        let (k, through) = pick.map_or((0, Some(home)), |k| (k, None));
        let i = left.remove(k);
        let via = vias(rig, through, &poses[i], approach);
        at = poses[i];
        route.steps.push(Step::Drive {
            pose: i,
            via,
            detour: through.is_some(),
        });
    }
    route
}

/// Candidates [`reachable`] draws per pose asked for before it gives up:
/// on the DOGHI stand-in's isotropic rig about a third of the workspace's
/// uniform draws pass (the default scenario's 102 are the passing ones of
/// its first 271), on the UR5e's a quarter; twenty leaves room for a rig
/// five times as tangled.
pub(crate) const REACH_DRAWS: usize = 20;

/// Candidates checked at once by [`reachable`] (in parallel), at least.
const REACH_CHUNK: usize = 32;

/// What a [`reachable`] draw that found too few had: how many of how many
/// candidates passed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shortfall {
    /// Candidates that passed.
    pub passed: usize,
    /// Candidates drawn (`count × REACH_DRAWS`, or all there were).
    pub drawn: usize,
}

/// The first `count` of `candidates` that every one of `rigs` (each with
/// its home pose) reaches from home, by the rule [`plan`] refuses by: the
/// straight joint path from home (with `approach`, through the pre-pose) is
/// clear (`check_approach`), so a route through them refuses none. Returns them in draw order with the
/// number of candidates drawn, or the [`Shortfall`] when fewer than `count`
/// of the first `count × REACH_DRAWS` pass. Deterministic: the candidates
/// are checked in parallel, taken in order.
pub fn reachable(
    rigs: &[(&NominalRig, Pose)],
    candidates: impl Iterator<Item = Pose>,
    count: usize,
    approach: Option<&OneSided>,
) -> Result<(Vec<Pose>, usize), Shortfall> {
    let mut candidates = candidates.take(count.saturating_mul(REACH_DRAWS));
    let mut out = Vec::with_capacity(count);
    let mut drawn = 0;
    while out.len() < count {
        let chunk: Vec<Pose> = candidates
            .by_ref()
            .take((count - out.len()).max(REACH_CHUNK))
            .collect();
        if chunk.is_empty() {
            return Err(Shortfall {
                passed: out.len(),
                drawn,
            });
        }
        let clear: Vec<bool> = chunk
            .par_iter()
            .map(|q| {
                rigs.iter()
                    .all(|(rig, home)| check_approach(rig, home, q, approach).is_empty())
            })
            .collect();
        for (q, ok) in chunk.into_iter().zip(clear) {
            if out.len() == count {
                break;
            }
            drawn += 1;
            if ok {
                out.push(q);
            }
        }
    }
    Ok((out, drawn))
}
