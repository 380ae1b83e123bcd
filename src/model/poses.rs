//! Pose sets: joint configurations at which the rig takes readings.

use crate::model::robot::JOINTS;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// A joint configuration, radians.
pub type Pose = [f64; JOINTS];

/// Most poses a pose set may hold (a scenario, a command-line count): well
/// beyond any calibration (hundreds) and still a stacked Jacobian of a few
/// hundred MB, where a larger count would exhaust memory or run for days.
pub const MAX_POSES: usize = 100_000;

/// `n` poses drawn uniformly in the joint box `ranges` (radians). Same seed, same poses.
pub fn uniform(ranges: &[(f64, f64); JOINTS], n: usize, seed: u64) -> Vec<Pose> {
    uniform_stream(ranges, seed).take(n).collect()
}

/// The endless draw whose first `n` poses are [`uniform`]'s, for drawing
/// until enough pass a test.
pub fn uniform_stream(ranges: &[(f64, f64); JOINTS], seed: u64) -> impl Iterator<Item = Pose> {
    let ranges = *ranges;
    let mut rng = StdRng::seed_from_u64(seed);
    std::iter::repeat_with(move || {
        std::array::from_fn(|j| rng.random_range(ranges[j].0..=ranges[j].1))
    })
}
