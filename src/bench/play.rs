//! Lost motion in the joints' gear trains, as a play (backlash) operator.
//!
//! Between motor and link sits a dead band of width `w`: the link does not
//! move until the motor has taken up the slack, then follows it trailing by
//! `w/2`. The play operator `y ← clamp(y, u − w/2, u + w/2)` is the standard
//! model of that hysteresis: it is deterministic, rate-independent, and after
//! any motion longer than `w` leaves the link at `u − s·w/2`, `s` the sign of
//! the last motion. A pose reached from two sides therefore differs by the
//! band, which is what ISO 9283's multi-directional test (vAP) measures.

use crate::model::poses::Pose;

/// The dead bands of the six joints and where each link sits within its band.
#[derive(Debug, Clone, PartialEq)]
pub struct Play {
    width: Vec<f64>,
    link: Pose,
}

impl Play {
    /// Bands of `width` (rad) with each link centred on the motor at `start`.
    pub fn new(width: Vec<f64>, start: Pose) -> Play {
        Play { width, link: start }
    }

    /// Moves the motors to `motor` and returns where the links now sit.
    pub fn follow(&mut self, motor: &[f64]) -> Pose {
        for ((y, w), u) in self.link.iter_mut().zip(&self.width).zip(motor) {
            *y = y.clamp(u - 0.5 * w, u + 0.5 * w);
        }
        self.link
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::robot::JOINTS;

    #[test]
    fn trails_by_half_the_band_after_a_long_motion_and_holds_inside_it() {
        let w = [0.01, 0.02, 0.0, 0.01, 0.01, 0.01];
        let mut p = Play::new(w.to_vec(), Pose::zeros(JOINTS));
        // Up by 0.1 rad: every link trails by w/2.
        let y = p.follow(&[0.1; JOINTS]);
        for j in 0..JOINTS {
            assert!(
                (y[j] - (0.1 - w[j] / 2.0)).abs() < 1e-15,
                "joint {j}: {}",
                y[j]
            );
        }
        // Back by less than the band: the link stays where it was.
        let y2 = p.follow(&[0.1 - 0.004; JOINTS]);
        assert_eq!(y2[1], y[1]);
        // Down past the band: now it leads by w/2, 2·(w/2) = w from the up-approach.
        let y3 = p.follow(&[0.0; JOINTS]);
        let y4 = p.follow(&[0.1; JOINTS]);
        assert!((y3[0] - 0.005).abs() < 1e-15);
        assert!((y4[0] - 0.095).abs() < 1e-15);
        // A zero band is the identity.
        assert_eq!(y4[2], 0.1);
    }
}
