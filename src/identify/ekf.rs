//! The extended Kalman filter identifier: the parameters are the state, each
//! pose's readings one update.
//!
//! The plain EKF linearises each update once, at the estimate before it, and
//! makes one pass. The iterated variant first iterates each update to its own
//! Gauss–Newton fixed point (Bell & Cathey's IEKF), then makes further passes
//! in which every update is linearised at the previous pass's estimate while
//! the prior stays at nominal: a linear Kalman pass over those linearised
//! readings is exactly one Gauss–Newton step on the batch MAP problem, so the
//! passes converge to the MAP estimate, and with noise-free readings to the
//! exact fit.

use crate::error::{Error, Result};
use crate::identify::{
    Estimate, Estimator, Iteration, Measurements, Summary, Termination, residuals,
    std_and_correlation,
};
use crate::kinematics::reading_jacobian;
use crate::model::{Model, ParamKind};
use nalgebra::{DMatrix, DVector};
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
    /// Gauss–Newton iterations per update (iterated variant).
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
            update_iterations: 10,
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
        // A drive at least as stiff as 1e4 N·m/rad (Harmonic Drive order: 1e4–1e5).
        ParamKind::Compliance => 1e-4,
    })
}

/// Identifies `subset` with an EKF from the nominal model.
///
/// `prior_sigma` holds one standard deviation per parameter of the model
/// (the user's belief about how far the real robot and rig are from nominal);
/// only the subset's entries are used.
pub fn ekf(
    model: &Model,
    data: &Measurements,
    subset: &[usize],
    prior_sigma: &DVector<f64>,
    options: &EkfOptions,
) -> Result<Estimate> {
    data.validate(model)?;
    let p = subset.len();
    let n = model.n_readings();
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
    let sigma = options.noise_sigma.max(options.noise_floor);
    let r_var = sigma * sigma;
    let x0 = model.nominal_params();
    let p0 = DMatrix::from_diagonal(&DVector::from_fn(p, |k, _| prior_sigma[subset[k]].powi(2)));
    let prior_scale = DVector::from_fn(p, |k, _| prior_sigma[subset[k]]);
    let m = data.readings.len();
    let cost = |x: &DVector<f64>| 0.5 * residuals(model, x, data).norm_squared();
    let initial_cost = cost(&x0);
    let mut iterations = Vec::new();

    // Pass 1: sequential updates, each linearised (and, iterated, re-linearised) at its own iterate.
    let (mut x, mut cov) = (x0.clone(), p0.clone());
    for (k, q) in data.poses.iter().enumerate() {
        let z = &data.readings[k * n..(k + 1) * n];
        let prior_x = x.clone();
        let rounds = if options.iterated {
            options.update_iterations.max(1)
        } else {
            1
        };
        let mut gain = DMatrix::zeros(p, n);
        let mut h = DMatrix::zeros(n, p);
        for _ in 0..rounds {
            let (r, jac) = reading_jacobian(model, &x, q);
            h = jac.select_columns(subset);
            // Innovation about the prior, linearised at the current iterate.
            let dx = DVector::from_fn(p, |a, _| prior_x[subset[a]] - x[subset[a]]);
            let innov = DVector::from_fn(n, |i, _| z[i] - r[i]) - &h * dx;
            gain = kalman_gain(&cov, &h, r_var)?;
            let step = &gain * innov;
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
        cov = joseph(&cov, &gain, &h, r_var);
    }
    let mut c = cost(&x);
    iterations.push(pass_record(c, m, &x, &x0, subset, &prior_scale));
    let mut termination = Termination::FunctionTolerance;

    if options.iterated {
        termination = Termination::MaxIterations;
        for _ in 1..options.max_passes {
            let lin = x.clone();
            let (mut xp, mut cp) = (x0.clone(), p0.clone());
            for (k, q) in data.poses.iter().enumerate() {
                let z = &data.readings[k * n..(k + 1) * n];
                let (r, jac) = reading_jacobian(model, &lin, q);
                let h = jac.select_columns(subset);
                // Linearised reading h(lin) + H·(x − lin), evaluated at the pass's estimate xp.
                let dx = DVector::from_fn(p, |a, _| xp[subset[a]] - lin[subset[a]]);
                let innov = DVector::from_fn(n, |i, _| z[i] - r[i]) - &h * dx;
                let gain = kalman_gain(&cp, &h, r_var)?;
                let step = &gain * innov;
                for (a, &i) in subset.iter().enumerate() {
                    xp[i] += step[a];
                }
                cp = joseph(&cp, &gain, &h, r_var);
            }
            let moved = (0..p)
                .map(|a| ((xp[subset[a]] - lin[subset[a]]) / prior_scale[a]).powi(2))
                .sum::<f64>()
                .sqrt();
            let new_cost = cost(&xp);
            x = xp;
            cov = cp;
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

/// `K = P·Hᵀ·(H·P·Hᵀ + R)⁻¹`.
///
/// With noise-free readings `R` is tiny and `H·P·Hᵀ` can lose definiteness to
/// rounding late in a pass; the pseudo-inverse then drops the directions
/// already known to rounding instead of failing.
fn kalman_gain(cov: &DMatrix<f64>, h: &DMatrix<f64>, r_var: f64) -> Result<DMatrix<f64>> {
    let pht = cov * h.transpose();
    let mut s = h * &pht;
    s = (&s + s.transpose()) * 0.5;
    for i in 0..s.nrows() {
        s[(i, i)] += r_var;
    }
    if let Some(chol) = s.clone().cholesky() {
        // K = P Hᵀ S⁻¹, solved as S Kᵀ = H P.
        return Ok(chol.solve(&pht.transpose()).transpose());
    }
    let smax = s.amax();
    let inv = s.pseudo_inverse(1e-14 * smax).map_err(|e| {
        Error::unidentifiable(format!(
            "EKF innovation covariance could not be inverted: {e}"
        ))
    })?;
    Ok(pht * inv)
}

/// Joseph-form covariance update, which stays symmetric positive semi-definite.
fn joseph(cov: &DMatrix<f64>, gain: &DMatrix<f64>, h: &DMatrix<f64>, r_var: f64) -> DMatrix<f64> {
    let p = cov.nrows();
    let a = DMatrix::identity(p, p) - gain * h;
    let mut out = &a * cov * a.transpose() + gain * gain.transpose() * r_var;
    // Symmetrise: rounding would otherwise accumulate asymmetry over hundreds of updates.
    out = (&out + out.transpose()) * 0.5;
    out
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
