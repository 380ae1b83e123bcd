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

use super::feasible::NominalRig;
use crate::bench::Infeasible;
use crate::model::poses::Pose;
use rayon::prelude::*;

/// One step of a route.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Drive to pose `pose` of the list through the `via` poses (empty for
    /// the direct move; home for a detour).
    Drive {
        /// Index in the pose list.
        pose: usize,
        /// Poses moved through on the way, in turn.
        via: Vec<Pose>,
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
            .filter(|s| matches!(s, Step::Drive { via, .. } if !via.is_empty()))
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

/// The route through `poses` from `start`, the robot's pose before the
/// first move, on `rig`'s nominal model with home `home`. Refusals come
/// first in the steps (they are decided before the run), in list order.
/// If the rig does not check moves ([`NominalRig::check_move`] finds
/// nothing), the route is the list in order, every move direct.
pub fn plan(rig: &NominalRig, home: &Pose, start: &Pose, poses: &[Pose]) -> Route {
    let mut route = Route::default();
    let mut left = Vec::with_capacity(poses.len());
    for (i, q) in poses.iter().enumerate() {
        let clash = rig.check_move(home, q);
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
            .position(|&i| rig.check_move(&at, &poses[i]).is_empty());
        // None clear: the first through home.
        let (k, via) = pick.map_or((0, vec![*home]), |k| (k, Vec::new()));
        let i = left.remove(k);
        at = poses[i];
        route.steps.push(Step::Drive { pose: i, via });
    }
    route
}

/// Candidates [`reachable`] draws per pose asked for before it gives up:
/// on the DOGHI stand-in's isotropic rig about a third of the workspace's
/// uniform draws pass (the default scenario's 102 are the passing ones of
/// its first 271), on the UR5e's a quarter; twenty leaves room for a rig
/// five times as tangled.
pub const REACH_DRAWS: usize = 20;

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
/// straight joint path from home is clear ([`NominalRig::check_move`]), so
/// a route through them refuses none. Returns them in draw order with the
/// number of candidates drawn, or the [`Shortfall`] when fewer than `count`
/// of the first `count × REACH_DRAWS` pass. Deterministic: the candidates
/// are checked in parallel, taken in order.
pub fn reachable(
    rigs: &[(&NominalRig, Pose)],
    candidates: impl Iterator<Item = Pose>,
    count: usize,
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
                    .all(|(rig, home)| rig.check_move(home, q).is_empty())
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
