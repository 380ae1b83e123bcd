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

use super::feasible::NominalRig;
use crate::bench::Infeasible;
use crate::model::poses::Pose;
use serde::Serialize;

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

/// What planning a route found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct RouteStats {
    /// Moves checked on the nominal model.
    pub checked: usize,
    /// Poses visited out of list order for a clear move.
    pub reordered: usize,
    /// Poses reached through home.
    pub detours: usize,
    /// Poses refused before the run (their path from home clashes).
    pub refused: usize,
}

impl std::ops::AddAssign for RouteStats {
    fn add_assign(&mut self, o: RouteStats) {
        self.checked += o.checked;
        self.reordered += o.reordered;
        self.detours += o.detours;
        self.refused += o.refused;
    }
}

/// A planned route: every pose of the list once, driven or refused.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Route {
    /// The steps in the order they are taken.
    pub steps: Vec<Step>,
    /// What planning found.
    pub stats: RouteStats,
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
        route.stats.checked += 1;
        if clash.is_empty() {
            left.push(i);
        } else {
            route.stats.refused += 1;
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
        let mut pick = None;
        for (k, &i) in left.iter().enumerate() {
            route.stats.checked += 1;
            if rig.check_move(&at, &poses[i]).is_empty() {
                pick = Some(k);
                break;
            }
        }
        let (k, via) = match pick {
            Some(k) => (k, Vec::new()),
            None => {
                route.stats.detours += 1;
                (0, vec![*home])
            }
        };
        if k > 0 {
            route.stats.reordered += 1;
        }
        let i = left.remove(k);
        at = poses[i];
        route.steps.push(Step::Drive { pose: i, via });
    }
    route
}
