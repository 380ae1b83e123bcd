//! The true robot and rig: the nominal model perturbed by seeded Gaussian errors.
//!
//! Only the bench and the evaluation see the truth; the identifier never does.

use crate::model::{Model, ParamKind};
use nalgebra::DVector;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Standard deviations of the true parameters about nominal, per group (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    /// Robot translations `a_j, b_j, c_7`, m.
    pub translation: f64,
    /// Robot rotations `alpha_j, beta_j, gamma_7`, rad.
    pub rotation: f64,
    /// Ground-point coordinates, m.
    pub ground: f64,
    /// Gripper-point coordinates, m.
    pub gripper: f64,
    /// Zero-setting errors `dl_i`, m.
    pub dl: f64,
}

impl Perturbation {
    /// The core issue's closed-loop spec: 1 mm, 2 mrad, 3 mm, 3 mm, 2 mm.
    pub const DEFAULT: Perturbation = Perturbation {
        translation: 1e-3,
        rotation: 2e-3,
        ground: 3e-3,
        gripper: 3e-3,
        dl: 2e-3,
    };

    /// The standard deviation for a parameter kind.
    pub fn sigma(&self, kind: ParamKind) -> f64 {
        match kind {
            ParamKind::RobotTranslation => self.translation,
            ParamKind::RobotRotation => self.rotation,
            ParamKind::Ground => self.ground,
            ParamKind::Gripper => self.gripper,
            ParamKind::ZeroOffset => self.dl,
        }
    }

    /// The standard deviation of every parameter of `model`, in vector order.
    pub fn sigmas(&self, model: &Model) -> DVector<f64> {
        DVector::from_fn(model.n_params(), |i, _| self.sigma(model.layout.kind(i)))
    }
}

/// Draws the true parameter vector: nominal plus `N(0, σ)` per parameter. Same seed, same truth.
pub fn draw(model: &Model, spec: &Perturbation, seed: u64) -> DVector<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let unit = Normal::new(0.0, 1.0).expect("unit normal is valid");
    let mut x = model.nominal_params();
    for i in 0..x.len() {
        x[i] += spec.sigma(model.layout.kind(i)) * unit.sample(&mut rng);
    }
    x
}
