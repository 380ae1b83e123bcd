//! The true robot and rig: the nominal model perturbed by seeded Gaussian errors.
//!
//! Only the bench and the evaluation see the truth; the identifier never does.

use crate::model::{Model, ParamKind};
use nalgebra::DVector;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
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
    pub(crate) fn sigma(&self, kind: ParamKind) -> f64 {
        match kind {
            ParamKind::RobotTranslation => self.translation,
            // The tracker's frame rotations: as uncertain as the robot's.
            ParamKind::RobotRotation | ParamKind::GroundRotation => self.rotation,
            ParamKind::Ground => self.ground,
            ParamKind::Gripper => self.gripper,
            ParamKind::ZeroOffset => self.dl,
            // Drawn by [`Truth::draw`] from the rig's sensor hardware instead.
            ParamKind::Gain => 0.0,
            // A translation's σ per metre of travel (1 mm/m by default).
            ParamKind::JointScale => self.translation,
            // The bench's drives are the physics settings' stiffness.
            ParamKind::Compliance | ParamKind::LinearCompliance => 0.0,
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

/// Everything true about one bench: the robot and rig parameters in model
/// terms, and the sensors' own hidden figures. Only the bench and the
/// evaluation see it.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    /// The true parameter vector in the model's layout. Its `dl` entries are the
    /// ones zeroing implies (see `zeroing_dl`), not independent draws.
    pub params: DVector<f64>,
    /// Each sensor's zero-setting error: the counter's preset at zeroing, m.
    pub zero_error: Vec<f64>,
    /// Sign (±1) of each sensor's drum non-linearity.
    pub nonlinearity_sign: Vec<f64>,
    /// Each encoder's edge phase at zero payout, in counts, `[0, 1)`.
    pub encoder_phase: Vec<f64>,
    /// Each sensor's scale (gain) error: its reading is `(1 + g)` times the
    /// payout, relative (all zero when the rig's `gain_sigma` is 0).
    pub gain: Vec<f64>,
}

impl Truth {
    /// Draws the truth: robot and rig parameters by [`draw`], then the sensors'
    /// zero-setting errors (σ from the rig's sensor hardware), non-linearity
    /// signs and encoder phases from a second stream of the same seed. The
    /// spec's `dl` σ is not used: on the bench the offsets follow from zeroing.
    pub fn draw(model: &Model, spec: &Perturbation, seed: u64) -> Truth {
        let mut params = draw(model, spec, seed);
        // A distinct stream, so the parameters stay those of `draw(seed)`.
        let mut rng = StdRng::seed_from_u64(seed ^ 0x5EB5_0125_7E40_D1A1);
        let unit = Normal::new(0.0, 1.0).expect("unit normal is valid");
        let n = model.n_sensors();
        let sigma = model.rig.hardware.zero_setting_sigma;
        let zero_error: Vec<f64> = (0..n).map(|_| sigma * unit.sample(&mut rng)).collect();
        let nonlinearity_sign = (0..n)
            .map(|_| if rng.random::<bool>() { 1.0 } else { -1.0 })
            .collect();
        let encoder_phase = (0..n).map(|_| rng.random::<f64>()).collect();
        // A third stream, so turning the gain error on changes no other draw.
        let gain_sigma = model.rig.hardware.gain_sigma;
        let gain: Vec<f64> = if gain_sigma > 0.0 {
            let mut rng = StdRng::seed_from_u64(seed ^ 0x6A1E_5CA1_E000_0001);
            (0..n).map(|_| gain_sigma * unit.sample(&mut rng)).collect()
        } else {
            vec![0.0; n]
        };
        for (i, g) in gain.iter().enumerate() {
            if let Some(k) = model.layout.gain(i) {
                params[k] = *g;
            }
        }
        // Zeroing sets each reading to its offset at home; a gain the model
        // has no parameter for stays out of `dl`, so it is an error of the
        // readings alone, `g·(d − d_home)`, that an ideal bench leaves out.
        let modelled: Vec<f64> = (0..n).map(|i| modelled_gain(model, &gain, i)).collect();
        let dl = zeroing_dl(model, &params, &zero_error, &modelled);
        for (i, v) in dl.iter().enumerate() {
            params[model.layout.dl(i)] = *v;
        }
        Truth {
            params,
            zero_error,
            nonlinearity_sign,
            encoder_phase,
            gain,
        }
    }
}

/// Sensor `i`'s gain error as far as `model` describes it: the drawn one
/// where the model has a gain parameter, none where it has not. The truth's
/// `dl` and an ideal bench's readings both follow it, so that the model's
/// parameters define what an ideal sensor reads.
pub(crate) fn modelled_gain(model: &Model, gain: &[f64], i: usize) -> f64 {
    model.layout.gain(i).map_or(0.0, |_| gain[i])
}

/// The `dl` that zeroing at the home pose implies in model terms:
/// `dl_i = (1 + g_i)(L0_i − d_i(home)) + e_i`, with `d_i` the true
/// nozzle-to-wire-end distance at home, `g_i` the gain error and `e_i` the
/// zero-setting error. The model's reading `(1 + g)(d − L0) + dl` then equals
/// the bench's `(1 + g)(d − d(home)) + e`.
pub(crate) fn zeroing_dl(
    model: &Model,
    x: &DVector<f64>,
    zero_error: &[f64],
    gain: &[f64],
) -> Vec<f64> {
    let d = crate::kinematics::distances(model, x, &model.rig.home);
    (0..model.n_sensors())
        .map(|i| (1.0 + gain[i]) * (model.l0[i] - d[i]) + zero_error[i])
        .collect()
}
