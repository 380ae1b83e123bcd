//! What is estimated: the structural subset of the identifiability analysis,
//! less every parameter the readings would determine worse than its prior.
//!
//! The analysis ([`super::identifiability`]) keeps a parameter whenever the
//! Jacobian has rank for it, however weakly: the isotropic rig's 3 mm eyelets
//! make the gripper frame's rotation identifiable on paper, through levers
//! the reading noise swamps. Here each selected parameter's σ is predicted,
//! `σ_k = σ_noise·√[(J_SᵀJ_S)⁻¹]_kk` (J at the starting point on the
//! calibration poses), and the parameter with the largest `σ_k/prior_k` is
//! held at nominal while that ratio exceeds 1, the prediction recomputed
//! after each drop (backward elimination, as FIGAROH's excitation selection
//! does). `σ_noise` is the user's when given, else the residual σ of a pilot
//! Newton–Raphson fit on the structural subset (dof-corrected): on the
//! realistic bench that is the robot's scatter, not the sensors'
//! repeatability, and on a noise-free bench it is rounding, so every
//! parameter stays. The subset is chosen once per calibration set and every
//! estimator estimates it, so they agree on what is held.

use crate::error::{Error, Result};
use crate::identify::evaluate::kabsch;
use crate::identify::identifiability::{Analysis, Gauge};
use crate::identify::normal::Stacked;
use crate::identify::weights::Weights;
use crate::identify::{Estimate, Measurements, NewtonOptions, newton_raphson_from};
use crate::kinematics::{gripper_point, tool_frame};
use crate::model::Model;
use nalgebra::{DMatrix, DVector, Vector3};
use serde::Serialize;

/// Why a parameter is estimated or held at nominal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Estimated: the readings determine it better than its prior.
    Identified,
    /// Held at nominal: the readings cannot see it apart from others (a
    /// gauge, or a dependency of the rig and poses); the null direction it
    /// leads is named.
    HeldGauge,
    /// Held at nominal: the readings would determine it with a predicted σ
    /// above its prior, so the nominal value is the better estimate.
    HeldWeak,
}

impl Status {
    /// As `parameters.csv` and report.json write it.
    pub fn name(self) -> &'static str {
        match self {
            Status::Identified => "identified",
            Status::HeldGauge => "held_gauge",
            Status::HeldWeak => "held_weak",
        }
    }
}

/// Where the reading σ of the selection came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseSource {
    /// Stated by the user (`identification.noise_mm`, [`super::Settings::noise_sigma`]).
    Given,
    /// The residual σ of the pilot Newton–Raphson fit on the structural subset.
    Pilot,
}

/// One parameter's place in the selection.
#[derive(Debug, Clone, Serialize)]
pub struct Choice {
    /// Estimated or held, and why.
    pub status: Status,
    /// Its prior σ (SI): what is known of it before the readings.
    pub prior: f64,
    /// The σ the readings would give it (SI): in the estimated subset for an
    /// identified parameter, when it was dropped for a weak one; `None` for
    /// a gauge-held one (the readings cannot see it).
    pub predicted_sigma: Option<f64>,
    /// For a gauge-held parameter: its null direction (the parameter with
    /// coefficient 1 and what moves with it) and that direction's gauge.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub held_by: Option<HeldBy>,
}

/// The null direction a gauge-held parameter leads.
#[derive(Debug, Clone, Serialize)]
pub struct HeldBy {
    /// World frame, gripper frame, or another dependency.
    pub gauge: Gauge,
    /// The combination, e.g. `a1 + 1.0000·B1.x + …`.
    pub direction: String,
}

/// What is estimated and what is held, with the σ behind the choice.
#[derive(Debug, Clone, Serialize)]
pub struct Selection {
    /// The reading σ the predicted σ assume, m (or the tracker's coordinates).
    pub noise_sigma: f64,
    /// Where it came from.
    pub noise_source: NoiseSource,
    /// The estimated subset: the analysis' selection in its order, less the weak.
    pub selected: Vec<usize>,
    /// The parameters held for the noise, in the order they were dropped.
    pub weak: Vec<usize>,
    /// Every parameter of the model, in vector order.
    pub parameters: Vec<Choice>,
}

impl Selection {
    /// Names of the parameters held for the noise, in drop order.
    pub fn weak_names<'a>(&self, model_names: &'a [String]) -> Vec<&'a str> {
        self.weak.iter().map(|&i| model_names[i].as_str()).collect()
    }
}

/// Chooses the estimated subset on `data` from the structural `analysis`:
/// the prior `prior` (one σ per parameter of the model), the reading σ
/// `noise` when given (else a pilot Newton–Raphson fit from `start` gives
/// it), the prediction at `start`. Returns the selection and the pilot fit,
/// if one was made (it is the Newton–Raphson estimate of the structural
/// subset, so a caller whose subset kept every parameter can reuse it).
pub(crate) fn select<Q: AsRef<[f64]>>(
    model: &Model,
    start: &DVector<f64>,
    data: &Measurements<Q>,
    analysis: &Analysis,
    prior: &DVector<f64>,
    noise: Option<f64>,
    newton: &NewtonOptions,
) -> Result<(Selection, Option<Estimate>)> {
    if prior.len() != model.n_params() {
        return Err(Error::input(format!(
            "expected {} prior standard deviations, found {}",
            model.n_params(),
            prior.len()
        )));
    }
    if let Some(i) = (0..prior.len()).find(|&i| !(prior[i] >= 0.0 && prior[i].is_finite())) {
        return Err(Error::input(format!(
            "prior σ of `{}` is {}: expected a non-negative finite number (0: known exactly, held at nominal)",
            model.names()[i],
            prior[i]
        )));
    }
    let (noise_sigma, noise_source, pilot) = match noise {
        Some(s) if s >= 0.0 && s.is_finite() => (s, NoiseSource::Given, None),
        Some(s) => {
            return Err(Error::input(format!(
                "reading noise σ {s}: expected a non-negative finite number"
            )));
        }
        None => {
            let pilot = newton_raphson_from(model, start, data, &analysis.selected, newton)?;
            (pilot.noise_sigma, NoiseSource::Pilot, Some(pilot))
        }
    };
    // Whitened as the estimators whiten them (a tracker's beam, unseen reflectors).
    let weights = Weights::of(model, data);
    let stacked = Stacked::at(
        model,
        start,
        data.poses,
        &analysis.selected,
        weights.as_ref(),
    );
    let (normal, _) = stacked.equations(&DVector::zeros(stacked.r.len()));
    let (selected, weak, predicted) = eliminate(&analysis.selected, &normal, prior, noise_sigma);
    let names = model.names();
    let parameters = (0..model.n_params())
        .map(|i| {
            let (status, predicted_sigma) = if let Some(s) = predicted[i] {
                let status = if selected.contains(&i) {
                    Status::Identified
                } else {
                    Status::HeldWeak
                };
                (status, Some(s))
            } else {
                (Status::HeldGauge, None)
            };
            let held_by = (status == Status::HeldGauge)
                .then(|| {
                    analysis
                        .null_space
                        .iter()
                        .find(|c| c.terms.first().is_some_and(|t| t.0 == names[i]))
                        .map(|c| HeldBy {
                            gauge: c.gauge,
                            direction: c.to_string(),
                        })
                })
                .flatten();
            Choice {
                status,
                prior: prior[i],
                predicted_sigma,
                held_by,
            }
        })
        .collect();
    Ok((
        Selection {
            noise_sigma,
            noise_source,
            selected,
            weak,
            parameters,
        },
        pilot,
    ))
}

/// The selection's rule alone, for a prediction without readings: the
/// structural subset `structural` with its normal matrix `normal` (`JᵀJ`,
/// subset order), the prior of every parameter and the reading σ. Returns
/// the estimated subset and the parameters held as weak, in drop order.
pub(crate) fn by_noise(
    structural: &[usize],
    normal: &DMatrix<f64>,
    prior: &DVector<f64>,
    noise_sigma: f64,
) -> (Vec<usize>, Vec<usize>) {
    let (kept, weak, _) = eliminate(structural, normal, prior, noise_sigma);
    (kept, weak)
}

/// Backward elimination on the structural subset `structural` with its
/// normal matrix `normal` (`JᵀJ`, subset order): drops the parameter of the
/// largest `σ_k/prior_k` while it exceeds 1. Returns the kept subset (in
/// `structural`'s order), the dropped ones in drop order, and each model
/// parameter's predicted σ (in the kept subset, or when dropped; `None` off
/// the structural subset).
fn eliminate(
    structural: &[usize],
    normal: &DMatrix<f64>,
    prior: &DVector<f64>,
    noise_sigma: f64,
) -> (Vec<usize>, Vec<usize>, Vec<Option<f64>>) {
    let mut predicted = vec![None; prior.len()];
    // Positions into `structural` still kept.
    let mut kept: Vec<usize> = (0..structural.len()).collect();
    let mut weak = Vec::new();
    loop {
        let sigma = predicted_sigma(normal, &kept, noise_sigma);
        for (a, &k) in kept.iter().enumerate() {
            predicted[structural[k]] = Some(sigma[a]);
        }
        // The worst ratio; a zero prior makes any σ infinitely worse (a
        // parameter known exactly is held), a zero σ none.
        let worst = kept
            .iter()
            .enumerate()
            .map(|(a, &k)| {
                let p = prior[structural[k]];
                let ratio = if p == 0.0 {
                    f64::INFINITY
                } else {
                    sigma[a] / p
                };
                (a, ratio)
            })
            .fold(None, |best: Option<(usize, f64)>, (a, r)| match best {
                Some((_, br)) if br >= r => best,
                _ => Some((a, r)),
            });
        match worst {
            Some((a, ratio)) if ratio > 1.0 => {
                weak.push(structural[kept[a]]);
                kept.remove(a);
            }
            _ => break,
        }
    }
    let selected = kept.iter().map(|&k| structural[k]).collect();
    (selected, weak, predicted)
}

/// `σ·√[(J_SᵀJ_S)⁻¹]_kk` for the positions `kept` of `normal`, from its
/// column-scaled submatrix (metres and radians alike conditioned); a
/// direction the factor cannot take (rank lost to rounding) gets ∞.
fn predicted_sigma(normal: &DMatrix<f64>, kept: &[usize], noise_sigma: f64) -> Vec<f64> {
    let p = kept.len();
    if p == 0 {
        return Vec::new();
    }
    let d: Vec<f64> = kept
        .iter()
        .map(|&k| {
            let v = normal[(k, k)].sqrt();
            if v > 0.0 { v } else { 1.0 }
        })
        .collect();
    let a = DMatrix::from_fn(p, p, |i, j| normal[(kept[i], kept[j])] / (d[i] * d[j]));
    let inv = match a.clone().cholesky() {
        Some(c) => c.inverse(),
        None => {
            // Only on a subset the analysis called full rank but rounding
            // does not: its pseudo-inverse's diagonal, the lost directions ∞.
            let Some(svd) = crate::linalg::svd(a, true, true) else {
                return vec![f64::INFINITY; p];
            };
            let top = svd.singular_values.max();
            let cut = 1e-14 * top;
            if svd.singular_values.iter().any(|&s| s <= cut) {
                return vec![f64::INFINITY; p];
            }
            match svd.pseudo_inverse(cut) {
                Ok(m) => m,
                Err(_) => return vec![f64::INFINITY; p],
            }
        }
    };
    (0..p)
        .map(|i| noise_sigma * inv[(i, i)].max(0.0).sqrt() / d[i])
        .collect()
}

/// Where the estimators start: the nominal parameters, with a tracker's
/// pose registered on its readings first (a Kabsch fit of the measured
/// points onto the nominal model's at the commanded poses), so that a
/// tracker set up anywhere is estimated from near its place and never
/// pulls the robot with it. A wire rig starts at nominal.
pub(crate) fn start<Q: AsRef<[f64]>>(model: &Model, data: &Measurements<Q>) -> DVector<f64> {
    let mut x = model.nominal_params();
    let Some(tracker) = &model.rig.tracker else {
        return x;
    };
    let ng = model.rig.gripper.len();
    let (mut seen, mut world) = (Vec::new(), Vec::new());
    for (k, q) in data.poses.iter().enumerate() {
        let tool = tool_frame(model, &x, q.as_ref());
        for g in 0..ng {
            let r = &data.readings[(k * ng + g) * 3..][..3];
            // A reflector not seen (NaN) takes no part.
            if r.iter().all(|v| v.is_finite()) {
                seen.push(Vector3::new(r[0], r[1], r[2]));
                world.push(tool.point(&gripper_point(model, &x, g)));
            }
        }
    }
    // Too few or collinear points leave the nominal pose as the start.
    let Some(registered) = kabsch(&seen, &world) else {
        return x;
    };
    // T = T_nom·Trans(x, y, z)·Rx(α)·Ry(β)·Rz(γ).
    let e = tracker.pose.inverse().mul(&registered);
    let [alpha, beta, gamma] = xyz_angles(&e.r);
    let i = model.layout.tracker();
    for (c, v) in [e.p.x, e.p.y, e.p.z, alpha, beta, gamma]
        .into_iter()
        .enumerate()
    {
        x[i + c] = v;
    }
    x
}

/// Angles `(α, β, γ)` with `R = Rx(α)·Ry(β)·Rz(γ)`.
fn xyz_angles(r: &nalgebra::Matrix3<f64>) -> [f64; 3] {
    let beta = r[(0, 2)].clamp(-1.0, 1.0).asin();
    let alpha = (-r[(1, 2)]).atan2(r[(2, 2)]);
    let gamma = (-r[(0, 1)]).atan2(r[(0, 0)]);
    [alpha, beta, gamma]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xyz_angles_invert_the_tracker_rotation_order() {
        use crate::model::frame::Frame;
        let (a, b, c) = (0.3, -0.4, 1.2);
        let f = Frame::identity().rotate_x(a).rotate_y(b).rotate_z(c);
        let got = xyz_angles(&f.r);
        for (g, w) in got.iter().zip([a, b, c]) {
            assert!((g - w).abs() < 1e-14, "{got:?}");
        }
    }

    use crate::kinematics::points::tracker_frame;
    use crate::kinematics::readings;
    use crate::model::poses;
    use crate::model::rig::Rig;
    use crate::model::robot::Robot;

    /// The registration recovers a tracker moved by 0.5 m and 20° exactly
    /// from the nominal robot's own readings.
    #[test]
    fn a_displaced_tracker_is_registered_on_its_readings() {
        let model = Model::new(Robot::load("doghi").unwrap(), Rig::load("tracker").unwrap());
        let mut truth = model.nominal_params();
        let i = model.layout.tracker();
        let moved = [0.3, -0.3, 0.26, 0.2, -0.25, 20f64.to_radians()];
        for (c, v) in moved.into_iter().enumerate() {
            truth[i + c] = v;
        }
        let set = poses::uniform(&model.rig.workspace, 12, 4);
        let readings: Vec<f64> = set
            .iter()
            .flat_map(|q| readings(&model, &truth, q))
            .collect();
        let data = Measurements {
            poses: &set,
            readings: &readings,
        };
        let x = start(&model, &data);
        let (a, b) = (
            tracker_frame(&model, &x).unwrap(),
            tracker_frame(&model, &truth).unwrap(),
        );
        assert!((a.p - b.p).norm() < 1e-12, "{:?} against {:?}", a.p, b.p);
        assert!((a.r - b.r).amax() < 1e-12);
        for c in 0..6 {
            assert!((x[i + c] - truth[i + c]).abs() < 1e-12, "T parameter {c}");
        }
    }

    /// Backward elimination on a diagonal normal matrix: each σ is
    /// `noise/√JᵀJ_kk`, and exactly those above their prior are dropped,
    /// worst first.
    #[test]
    fn elimination_drops_what_is_worse_than_its_prior() {
        let normal = DMatrix::from_diagonal(&DVector::from_vec(vec![1e6, 1e2, 1e4, 1.0]));
        let prior = DVector::from_vec(vec![1e-2, 2e-2, 2e-2, 0.5, 1.0]);
        let (kept, weak, predicted) = eliminate(&[0, 1, 2, 3], &normal, &prior, 0.1);
        // σ: 1e-4, 1e-2, 1e-3, 0.1 against priors 1e-2, 2e-2, 2e-2, 0.5: none above.
        assert_eq!(kept, vec![0, 1, 2, 3]);
        assert!(weak.is_empty());
        assert!((predicted[1].unwrap() - 1e-2).abs() < 1e-15);
        let (kept, weak, predicted) = eliminate(&[0, 1, 2, 3], &normal, &prior, 1.0);
        // σ 1e-3, 0.1, 1e-2, 1: ratios 0.1, 5, 0.5, 2: 1, then 3 dropped.
        assert_eq!(kept, vec![0, 2]);
        assert_eq!(weak, vec![1, 3]);
        assert!((predicted[3].unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(predicted[4], None);
        // A zero prior holds its parameter even at a stated σ of 0.
        let mut known = prior.clone();
        known[2] = 0.0;
        let (kept, weak, _) = eliminate(&[0, 1, 2, 3], &normal, &known, 0.0);
        assert_eq!((kept, weak), (vec![0, 1, 3], vec![2]));
    }
}
