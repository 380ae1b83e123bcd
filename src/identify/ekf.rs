//! The extended Kalman filter identifier: the parameters are the state, each
//! pose's readings one update.
//!
//! The plain EKF linearises each update once, at the estimate before it, and
//! makes one pass. The iterated variant first relinearises each update at
//! its own iterate (Bell & Cathey's IEKF, `update_iterations` Gauss–Newton
//! iterations per update), then makes further passes in which every update is
//! linearised at the previous pass's estimate while the prior stays at
//! nominal: a linear Kalman pass over those linearised readings is exactly one
//! Gauss–Newton step on the batch MAP problem, so the passes converge to the
//! MAP estimate, and with noise-free readings to the exact fit.
//!
//! The passes reach the same MAP from wherever pass 1 ends, so its updates are
//! iterated twice, not to their own fixed points, which took 1.4–1.9 times as
//! long (`cargo bench --bench identify`, `iterated_ekf_10_updates_…` against
//! `iterated_ekf_…`): on 18 noise-free truths (the isotropic and portal rigs, 1×, 3× and
//! 10× the default spread) 1, 2 and 10 iterations per update ended at the
//! same estimate in as many passes, give or take two
//! (`tests/it/ekf.rs`, `the_first_pass_iterations_do_not_move_the_map_estimate`).

use crate::error::{Error, Result};
use crate::identify::normal::Stacked;
use crate::identify::weights::Weights;
use crate::identify::{
    Estimate, Estimator, Iteration, Measurements, Summary, Termination, std_and_correlation,
};
use crate::kinematics::reading_rows;
use crate::model::{Model, ParamKind};
use nalgebra::{Cholesky, DMatrix, DMatrixView, DVector, Dyn};
use serde::Serialize;

/// Filter settings.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EkfOptions {
    /// Iterated variant (true) or the plain one-pass EKF (false).
    pub iterated: bool,
    /// Reading noise σ for R = σ²·I, m.
    pub noise_sigma: f64,
    /// Floor on σ: readings are never trusted beyond this, m (keeps R invertible on noise-free data).
    pub noise_floor: f64,
    /// Floor on σ in the first, sequential pass alone, m (at least
    /// `noise_floor`). Each of its updates is linearised at its own iterate:
    /// trusted too far, one takes its linearised readings for exact and the
    /// pass diverges where the readings are far from linear (a tracker's,
    /// metres from its rotation errors). The later passes relinearise the
    /// whole set at once and take `noise_floor`, so that a prior the
    /// readings outweigh does not bias noise-free data.
    pub first_pass_floor: f64,
    /// Gauss–Newton iterations per update of the first pass (iterated
    /// variant), fewer when an update has converged.
    pub update_iterations: usize,
    /// Passes over the data (iterated variant).
    pub max_passes: usize,
    /// Stop passing when a pass moves the estimate by less than this many prior σ (RMS).
    pub pass_tolerance: f64,
}

impl Default for EkfOptions {
    fn default() -> Self {
        EkfOptions {
            iterated: true,
            noise_sigma: 1e-4,
            noise_floor: 1e-9,
            first_pass_floor: 1e-9,
            update_iterations: 2,
            max_passes: 20,
            pass_tolerance: 1e-10,
        }
    }
}

/// The prior σ of every parameter of `model` when the caller has none: 1 mm
/// on the robot's translation errors, 2 mrad on its rotation errors, 3 mm on
/// the ground and gripper points, 2 mm on the zero-setting errors, 0.05 % on
/// the sensor gains, 1e-4 rad/(N·m) on the joint compliances (a rig
/// built and zeroed with ordinary care; the bench's default truth has the same spread).
pub fn default_prior(model: &Model) -> DVector<f64> {
    DVector::from_fn(model.n_params(), |i, _| match model.layout.kind(i) {
        ParamKind::RobotTranslation => 1e-3,
        ParamKind::RobotRotation | ParamKind::GroundRotation => 2e-3,
        ParamKind::Ground | ParamKind::Gripper => 3e-3,
        ParamKind::ZeroOffset => 2e-3,
        // A drum radius within 0.05 % (docs/sensors.md).
        ParamKind::Gain => 5e-4,
        // A linear axis's travel within 0.05 % (a ball screw's lead error order).
        ParamKind::JointScale => 5e-4,
        // A drive at least as stiff as 1e4 N·m/rad (Harmonic Drive order: 1e4–1e5).
        ParamKind::Compliance => 1e-4,
        // An axis at least as stiff as 1e6 N/m (a ball-screw axis's is 1e8 order).
        ParamKind::LinearCompliance => 1e-6,
    })
}

/// Identifies `subset` with an EKF from the nominal model.
///
/// `prior_sigma` holds one standard deviation per parameter of the model
/// (the user's belief about how far the real robot and rig are from nominal);
/// only the subset's entries are used.
pub fn ekf<Q: AsRef<[f64]>>(
    model: &Model,
    data: &Measurements<Q>,
    subset: &[usize],
    prior_sigma: &DVector<f64>,
    options: &EkfOptions,
) -> Result<Estimate> {
    ekf_from(
        model,
        &model.nominal_params(),
        data,
        subset,
        prior_sigma,
        options,
    )
}

/// As [`ekf`], with the prior centred on `start` instead of nominal (a
/// tracker's registered pose, [`crate::identify::selection`]); the
/// parameters outside `subset` stay where `start` has them.
pub(crate) fn ekf_from<Q: AsRef<[f64]>>(
    model: &Model,
    start: &DVector<f64>,
    data: &Measurements<Q>,
    subset: &[usize],
    prior_sigma: &DVector<f64>,
    options: &EkfOptions,
) -> Result<Estimate> {
    check_inputs(model, start, data, subset, prior_sigma)?;
    let p = subset.len();
    let sigma = options.noise_sigma.max(options.noise_floor);
    let r_var = sigma * sigma;
    let first_sigma = sigma.max(options.first_pass_floor);
    let x0 = start.clone();
    let p0 = DMatrix::from_diagonal(&DVector::from_fn(p, |k, _| prior_sigma[subset[k]].powi(2)));
    let prior_scale = DVector::from_fn(p, |k, _| prior_sigma[subset[k]]);
    // Whitened readings keep R = σ²·I: the weights are relative to the model's σ.
    let weights = Weights::of(model, data);
    let w = weights.as_ref();
    let m = w.map_or(data.readings.len(), Weights::seen);
    let measured = match w {
        Some(w) => DVector::from_vec(w.whiten_all(data.readings)),
        None => DVector::from_column_slice(data.readings),
    };
    let initial_cost =
        0.5 * (&measured - Stacked::at(model, &x0, data.poses, &[], w).r).norm_squared();
    let mut iterations = Vec::new();

    // Pass 1: sequential updates, each linearised (and, iterated, re-linearised) at its own iterate.
    let (mut x, mut cov) = sequential_pass(
        model,
        data,
        subset,
        w,
        &measured,
        (&x0, &p0, &prior_scale),
        first_sigma * first_sigma,
        options,
    )?;
    // Readings and Jacobian at the estimate: its cost, and the next pass's linearisation.
    let mut at = Stacked::at(model, &x, data.poses, subset, w);
    let mut c = 0.5 * (&measured - &at.r).norm_squared();
    iterations.push(pass_record(c, m, &x, &x0, subset, &prior_scale));
    let mut termination = Termination::FunctionTolerance;

    // The last pass's information matrix, whose inverse is the covariance.
    let mut information = None;
    if options.iterated {
        termination = Termination::MaxIterations;
        for _ in 1..options.max_passes {
            let lin = x.clone();
            let linear = Linearised {
                measured: &measured,
                readings: &at,
                at: &lin,
            };
            let (xp, factor) = information_pass(&linear, &x0, subset, &prior_scale, r_var)?;
            let moved = (0..p)
                .map(|a| ((xp[subset[a]] - lin[subset[a]]) / prior_scale[a]).powi(2))
                .sum::<f64>()
                .sqrt();
            at = Stacked::at(model, &xp, data.poses, subset, w);
            let new_cost = 0.5 * (&measured - &at.r).norm_squared();
            x = xp;
            information = Some(factor);
            let previous_cost = std::mem::replace(&mut c, new_cost);
            iterations.push(pass_record(c, m, &x, &lin, subset, &prior_scale));
            if moved <= options.pass_tolerance * (p as f64).sqrt() {
                termination = Termination::ParameterTolerance;
                break;
            }
            if (previous_cost - c).abs() <= 1e-12 * previous_cost {
                termination = Termination::FunctionTolerance;
                break;
            }
        }
    }

    if let Some(info) = information {
        let inv = info.inverse();
        cov = DMatrix::from_fn(p, p, |a, b| {
            r_var * inv[(a, b)] * prior_scale[a] * prior_scale[b]
        });
    }
    let dof = (m.saturating_sub(p)).max(1) as f64;
    let (std_dev, correlation) = std_and_correlation(&cov);
    Ok(Estimate {
        params: x,
        layout: model.layout,
        subset: subset.to_vec(),
        noise_sigma: (2.0 * c / dof).sqrt(),
        covariance: cov,
        std_dev,
        correlation,
        summary: Summary::new(
            if options.iterated {
                Estimator::IteratedEkf
            } else {
                Estimator::OnePassEkf
            },
            initial_cost,
            iterations,
            termination,
            m,
            p,
        ),
    })
}

/// Refuses what the filter cannot start from: no parameter or no pose, a
/// prior σ per parameter that is not positive and finite, a start of another
/// length.
fn check_inputs<Q: AsRef<[f64]>>(
    model: &Model,
    start: &DVector<f64>,
    data: &Measurements<Q>,
    subset: &[usize],
    prior_sigma: &DVector<f64>,
) -> Result<()> {
    data.validate(model)?;
    let p = subset.len();
    if p == 0 || data.poses.is_empty() {
        return Err(Error::unidentifiable(
            "the EKF needs at least one parameter and one pose",
        ));
    }
    if prior_sigma.len() != model.n_params() {
        return Err(Error::input(format!(
            "expected {} prior standard deviations, found {}",
            model.n_params(),
            prior_sigma.len()
        )));
    }
    if let Some(k) = subset
        .iter()
        .position(|&i| !(prior_sigma[i] > 0.0 && prior_sigma[i].is_finite()))
    {
        return Err(Error::input(format!(
            "prior σ of `{}` is {}: expected a positive finite number",
            model.names()[subset[k]],
            prior_sigma[subset[k]]
        )));
    }
    if start.len() != model.n_params() {
        return Err(Error::input(format!(
            "expected a start of {} parameters, found {}",
            model.n_params(),
            start.len()
        )));
    }
    Ok(())
}

/// The first pass: one measurement update per pose in order, each linearised
/// (and, iterated, re-linearised) at its own iterate, from the prior
/// `(x0, p0)` whose σ are `prior_scale`: the estimate and its covariance.
#[allow(clippy::too_many_arguments)]
fn sequential_pass<Q: AsRef<[f64]>>(
    model: &Model,
    data: &Measurements<Q>,
    subset: &[usize],
    w: Option<&Weights>,
    measured: &DVector<f64>,
    (x0, p0, prior_scale): (&DVector<f64>, &DMatrix<f64>, &DVector<f64>),
    r_var: f64,
    options: &EkfOptions,
) -> Result<(DVector<f64>, DMatrix<f64>)> {
    let (p, n) = (subset.len(), model.n_readings());
    let (mut x, mut cov) = (x0.clone(), p0.clone());
    // One pose's readings and Jacobian rows, reused (`reading_rows` writes
    // the same entries every time).
    let mut r = vec![0.0; n];
    let mut rows = DMatrix::zeros(n, model.n_params());
    for (k, q) in data.poses.iter().enumerate() {
        let z = &measured.as_slice()[k * n..(k + 1) * n];
        let prior_x = x.clone();
        let rounds = if options.iterated {
            options.update_iterations.max(1)
        } else {
            1
        };
        let mut update = None;
        for _ in 0..rounds {
            reading_rows(model, &x, q.as_ref(), &mut r, &mut rows, 0);
            if let Some(w) = w {
                w.whiten(k, &mut r);
                w.whiten_rows(k, &mut rows);
            }
            // `Hᵀ` (p × n) straight from the subset's columns: the products
            // below want it so.
            let ht = DMatrix::from_fn(p, n, |a, i| rows[(i, subset[a])]);
            // Innovation about the prior, linearised at the current iterate.
            let dx = DVector::from_fn(p, |a, _| prior_x[subset[a]] - x[subset[a]]);
            let innov = DVector::from_fn(n, |i, _| z[i] - r[i]) - ht.tr_mul(&dx);
            let u = Update::new(&cov, &ht, r_var)?;
            let step = &u.gain * innov;
            update = Some(u);
            let mut moved = 0.0f64;
            let mut next = prior_x.clone();
            for (a, &i) in subset.iter().enumerate() {
                next[i] += step[a];
                moved = moved.max(((next[i] - x[i]) / prior_scale[a]).abs());
            }
            x = next;
            if moved < 1e-12 {
                break;
            }
        }
        if let Some(u) = update {
            cov = u.joseph(&cov);
        }
    }
    Ok((x, cov))
}

/// One measurement update's gain `K = P·Hᵀ·S⁻¹` and what the covariance
/// update reuses of it: `P·Hᵀ` and the innovation covariance `S = H·P·Hᵀ + R`.
struct Update {
    gain: DMatrix<f64>,
    pht: DMatrix<f64>,
    s: DMatrix<f64>,
}

impl Update {
    /// The update of covariance `cov` by readings with Jacobian `H`, given as
    /// `ht = Hᵀ`, and noise variance `r_var`.
    ///
    /// With noise-free readings `R` is tiny and `H·P·Hᵀ` can lose definiteness to
    /// rounding late in a pass; the pseudo-inverse then drops the directions
    /// already known to rounding instead of failing.
    fn new(cov: &DMatrix<f64>, ht: &DMatrix<f64>, r_var: f64) -> Result<Update> {
        let pht = cov * ht;
        let mut s = ht.tr_mul(&pht);
        let n = s.nrows();
        for i in 0..n {
            for j in 0..i {
                let v = (s[(i, j)] + s[(j, i)]) * 0.5;
                s[(i, j)] = v;
                s[(j, i)] = v;
            }
            s[(i, i)] += r_var;
        }
        // S is n × n (one pose's readings): its inverse costs n small solves,
        // where solving S Kᵀ = H P would cost p of them.
        let s_inv = match s.clone().cholesky() {
            Some(chol) => chol.inverse(),
            None => {
                let smax = s.amax();
                crate::linalg::pseudo_inverse(s.clone(), 1e-14 * smax).ok_or_else(|| {
                    Error::unidentifiable(
                        "EKF innovation covariance could not be inverted: not finite, or its SVD did not converge",
                    )
                })?
            }
        };
        let gain = &pht * s_inv;
        Ok(Update { gain, pht, s })
    }

    /// The Joseph-form covariance update `(I − KH)P(I − KH)ᵀ + K·R·Kᵀ`, which
    /// stays symmetric positive semi-definite and is first-order insensitive to
    /// errors in `K`. Expanded (`H·P = (P·Hᵀ)ᵀ`, `P` symmetric) it is
    /// `P − K(PHᵀ)ᵀ + (K·S − PHᵀ)Kᵀ`: rank-`n` corrections (`n` readings),
    /// O(n·p²) instead of the O(p³) of forming `I − KH`, here as the one
    /// product `P + [K·S − PHᵀ, −K]·[K, PHᵀ]ᵀ`.
    fn joseph(&self, cov: &DMatrix<f64>) -> DMatrix<f64> {
        let k = &self.gain;
        let (p, n) = k.shape();
        let mut left = DMatrix::zeros(p, 2 * n);
        left.columns_mut(0, n).copy_from(&(k * &self.s - &self.pht));
        left.columns_mut(n, n).copy_from(&(-k));
        let mut right = DMatrix::zeros(p, 2 * n);
        right.columns_mut(0, n).copy_from(k);
        right.columns_mut(n, n).copy_from(&self.pht);
        // `rightᵀ` as a strided view: the GEMM reads it without a copy.
        let right_t = DMatrixView::from_slice_with_strides(right.as_slice(), 2 * n, p, p, 1);
        let mut out = cov.clone();
        out.gemm(1.0, &left, &right_t, 1.0);
        // Symmetrise: rounding would otherwise accumulate asymmetry over hundreds of updates.
        for i in 0..p {
            for j in 0..i {
                let v = (out[(i, j)] + out[(j, i)]) * 0.5;
                out[(i, j)] = v;
                out[(j, i)] = v;
            }
        }
        out
    }
}

/// The information matrix of a pass, `H̃ᵀH̃ + r·I`, ready to solve with: its
/// Cholesky factor, or, when rounding left it indefinite, its pseudo-inverse.
enum Information {
    Factor(Cholesky<f64, Dyn>),
    Pseudo(DMatrix<f64>),
}

impl Information {
    fn solve(&self, b: &DVector<f64>) -> DVector<f64> {
        match self {
            Information::Factor(c) => c.solve(b),
            Information::Pseudo(inv) => inv * b,
        }
    }

    fn inverse(&self) -> DMatrix<f64> {
        match self {
            Information::Factor(c) => c.inverse(),
            Information::Pseudo(inv) => inv.clone(),
        }
    }
}

/// Readings linearised at `at` (`h(at)` and the subset's columns of
/// `∂h/∂x`, in `readings`), and what was measured.
struct Linearised<'a> {
    measured: &'a DVector<f64>,
    readings: &'a Stacked,
    at: &'a DVector<f64>,
}

/// One pass of the iterated filter over the readings linearised at `lin.at`,
/// with the prior `(x0, P0 = S²)`, `S = diag(prior_scale)`; returns the
/// estimate and the information matrix, whose inverse times `r·S²` is the
/// covariance (formed only for the last pass).
///
/// A linear Kalman pass over `h(lin) + H·(x − lin)` ends, whatever the order
/// of its updates, at the batch linear MAP estimate
/// `P = (P0⁻¹ + HᵀH/r)⁻¹`, `x = x0 + P·Hᵀ(z − h(lin) − H·(x0 − lin))/r`:
/// one normal-equation solve per pass instead of a covariance update per
/// pose. It is solved in prior-scaled coordinates `u = S⁻¹(x − x0)`, where
/// the matrix is `H̃ᵀH̃ + r·I` with `H̃ = H·S`.
fn information_pass(
    lin: &Linearised,
    x0: &DVector<f64>,
    subset: &[usize],
    prior_scale: &DVector<f64>,
    r_var: f64,
) -> Result<(DVector<f64>, Information)> {
    let p = subset.len();
    // With `H̃ = H·S`, `e = z − h(lin)` and `u = S⁻¹(x − x0)`, the pass's MAP
    // solves `(H̃ᵀH̃ + r·I)·u = H̃ᵀ(e + H̃·u_lin)`; it is solved for the step
    // `u − u_lin`, whose right side `H̃ᵀe − r·u_lin` vanishes at the MAP, so
    // its rounding shrinks with the step instead of staying at that of
    // `H̃ᵀH̃·u_lin` (a floor that kept the passes ~5e-9 prior σ apart, above the
    // tolerance, on a portal rig at 10× the default spread:
    // `tests/it/ekf.rs`). `H̃ᵀH̃ = S·HᵀH·S`, from `H`'s own normal equations.
    let (hth, hte) = lin.readings.equations(&(lin.measured - &lin.readings.r));
    let u_lin = DVector::from_fn(p, |a, _| {
        (lin.at[subset[a]] - x0[subset[a]]) / prior_scale[a]
    });
    let rhs = hte.component_mul(prior_scale) - &u_lin * r_var;
    let mut info = DMatrix::from_fn(p, p, |a, b| prior_scale[a] * hth[(a, b)] * prior_scale[b]);
    for i in 0..p {
        info[(i, i)] += r_var;
    }
    let factor = match info.clone().cholesky() {
        Some(chol) => Information::Factor(chol),
        // As in `Update::new`: directions known to rounding are dropped, not failed on.
        None => {
            let top = info.amax();
            Information::Pseudo(crate::linalg::pseudo_inverse(info, 1e-14 * top).ok_or_else(
                || {
                    Error::unidentifiable(
                        "EKF information matrix could not be inverted: not finite, or its SVD did not converge",
                    )
                },
            )?)
        }
    };
    let du = factor.solve(&rhs);
    let mut x = lin.at.clone();
    for (a, &i) in subset.iter().enumerate() {
        x[i] += prior_scale[a] * du[a];
    }
    Ok((x, factor))
}

fn pass_record(
    cost: f64,
    m: usize,
    x: &DVector<f64>,
    from: &DVector<f64>,
    subset: &[usize],
    scale: &DVector<f64>,
) -> Iteration {
    let step = subset
        .iter()
        .enumerate()
        .map(|(a, &i)| ((x[i] - from[i]) / scale[a]).powi(2))
        .sum::<f64>()
        .sqrt();
    Iteration {
        cost,
        rms: (2.0 * cost / m as f64).sqrt(),
        step_norm: step,
        damping: 0.0,
        rejected: 0,
        kept: subset.len(),
    }
}
