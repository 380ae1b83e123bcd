//! The order a planned grid is visited in: the bench moves from each pose
//! to the next and refuses a pose whose approach clashes, so the planner
//! checks each move ([`NominalRig::check_move`]) and puts a pose whose
//! approach would clash later, where another pose gives it a clear one.

use super::feasible::NominalRig;
use crate::model::poses::Pose;
use serde::Serialize;

/// How the grid's moves were checked.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct MoveOrder {
    /// Moves checked (the grid's poses from the rig's home pose on).
    pub moves: usize,
    /// Poses visited out of draw order to avoid a clash on the way.
    pub deferred: usize,
    /// Moves that clash in the chosen order all the same (their pose will be
    /// refused by the bench).
    pub clashing: usize,
}

/// The order to visit `grid` in from `start`: at each step the first pose,
/// in draw order, whose move from the current pose is clear; when none is,
/// the first of them (its move clashes, and is counted).
pub fn visit_order(rig: &NominalRig, start: &Pose, grid: &[Pose]) -> (Vec<usize>, MoveOrder) {
    let mut left: Vec<usize> = (0..grid.len()).collect();
    let mut order = Vec::with_capacity(grid.len());
    let mut stats = MoveOrder {
        moves: grid.len(),
        ..MoveOrder::default()
    };
    let mut at = *start;
    while !left.is_empty() {
        let pick = match left
            .iter()
            .position(|&i| rig.check_move(&at, &grid[i]).is_empty())
        {
            Some(k) => k,
            None => {
                stats.clashing += 1;
                0
            }
        };
        if pick > 0 {
            stats.deferred += 1;
        }
        let i = left.remove(pick);
        at = grid[i];
        order.push(i);
    }
    (order, stats)
}
