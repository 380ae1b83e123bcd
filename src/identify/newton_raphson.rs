//! The "Newton–Raphson" identifier (the paper's term): Gauss–Newton on an
//! identifiable subset, with truncated-SVD steps and a Levenberg–Marquardt
//! safeguard, after Ceres' split of problem, solver and summary.
//!
//! It takes a nominal [`Model`], the commanded poses and the readings, and
//! nothing else: it does not know whether the readings came from the bench or
//! from a real rig.

use crate::error::{Error, Result};
use crate::identify::Estimator;
use crate::identify::normal::Stacked;
use crate::identify::selection::{Choice, Selection};
use crate::identify::weights::Weights;
use crate::kinematics::readings;
use crate::model::poses::Pose;
use crate::model::{Model, ParamLayout};
use nalgebra::{Cholesky, DMatrix, DVector, Dyn, SymmetricEigen};
use serde::Serialize;
use std::cell::OnceCell;

/// What to identify from: poses and, for each, one reading per sensor (m).
///
/// A pose is a 6R [`Pose`] by default; any `Q` that reads as one angle per
/// joint of the model (`Vec<f64>`, `[f64; 7]`) takes an arm of any joint
/// count ([`crate::model::robot::Robot::parse_serial`]).
#[derive(Debug)]
pub struct Measurements<'a, Q = Pose> {
    /// Commanded joint angles of each pose (what the joint encoders report).
    pub poses: &'a [Q],
    /// Readings, `poses.len() × n_sensors`, pose-major.
    pub readings: &'a [f64],
}

// By hand: a derive would ask `Q: Copy` of the poses behind the reference.
impl<Q> Clone for Measurements<'_, Q> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<Q> Copy for Measurements<'_, Q> {}

impl<Q: AsRef<[f64]>> Measurements<'_, Q> {
    /// Checks the shape and that every reading is finite.
    pub(crate) fn validate(&self, model: &Model) -> Result<()> {
        let n = model.n_readings();
        if let Some((k, q)) = self
            .poses
            .iter()
            .enumerate()
            .find(|(_, q)| q.as_ref().len() != model.n_joints())
        {
            return Err(Error::input(format!(
                "pose {k} has {} joint angles: expected {} (one per joint of `{}`)",
                q.as_ref().len(),
                model.n_joints(),
                model.robot.name
            )));
        }
        if self.readings.len() != self.poses.len() * n {
            return Err(Error::input(format!(
                "expected {} readings ({} poses × {n} sensors), found {}",
                self.poses.len() * n,
                self.poses.len(),
                self.readings.len()
            )));
        }
        // NaN is a reading not taken (a reflector the tracker did not see);
        // an infinity is no reading at all.
        if let Some(i) = self.readings.iter().position(|r| r.is_infinite()) {
            return Err(Error::input(format!(
                "reading {} of pose {} is {}: expected a finite length (or NaN: not taken)",
                i % n + 1,
                i / n,
                self.readings[i]
            )));
        }
        if let Some(k) = (0..self.poses.len())
            .find(|k| self.readings[k * n..(k + 1) * n].iter().all(|r| r.is_nan()))
        {
            return Err(Error::input(format!(
                "pose {k} has no reading taken (all NaN): expected at least one"
            )));
        }
        if let Some(k) = self
            .poses
            .iter()
            .position(|q| q.as_ref().iter().any(|v| !v.is_finite()))
        {
            return Err(Error::input(format!(
                "pose {k} has a non-finite joint angle"
            )));
        }
        Ok(())
    }
}

/// Newton–Raphson's settings.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct NewtonOptions {
    /// Iteration cap.
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub function_tolerance: f64,
    /// Stop when the scaled step is below this fraction of the scaled parameters.
    pub parameter_tolerance: f64,
    /// Singular values below this fraction of the largest are dropped from the step.
    pub truncation: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            max_iterations: 50,
            function_tolerance: 1e-10,
            parameter_tolerance: 1e-12,
            truncation: 1e-8,
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Termination {
    /// The relative cost decrease fell below `function_tolerance`.
    FunctionTolerance,
    /// The step fell below `parameter_tolerance`.
    ParameterTolerance,
    /// The residuals are at rounding level: no step can lower the cost further.
    RoundingLevel,
    /// `max_iterations` reached before convergence.
    MaxIterations,
}

impl Termination {
    /// A sentence for the summary.
    pub fn describe(self) -> &'static str {
        match self {
            Termination::FunctionTolerance => {
                "converged: the relative cost decrease fell below the function tolerance"
            }
            Termination::ParameterTolerance => {
                "converged: the step fell below the parameter tolerance"
            }
            Termination::RoundingLevel => {
                "converged: the residuals are at rounding level and no step lowers the cost"
            }
            Termination::MaxIterations => "NOT converged: the iteration cap was reached",
        }
    }

    /// True unless the iteration cap was hit.
    pub fn converged(self) -> bool {
        self != Termination::MaxIterations
    }
}

/// One accepted iteration.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Iteration {
    /// ½‖r_measured − r_model‖² after the step, m².
    pub cost: f64,
    /// RMS residual after the step (E_T on the calibration set), m.
    pub rms: f64,
    /// Norm of the parameter step, scaled: metres of reading change for
    /// Newton–Raphson, prior standard deviations for the EKF passes.
    pub step_norm: f64,
    /// Levenberg–Marquardt damping used (0: a pure Gauss–Newton step).
    pub damping: f64,
    /// Trial steps rejected before this one was accepted.
    pub rejected: usize,
    /// Singular values kept in the step.
    pub kept: usize,
}

/// What happened, Ceres-style.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The estimator (`algorithm` in JSON, by its long name: `newton_raphson`, …).
    #[serde(rename = "algorithm", serialize_with = "long_name")]
    pub estimator: Estimator,
    /// Cost at the start (nominal model), m².
    pub initial_cost: f64,
    /// RMS residual at the start, m.
    pub initial_rms: f64,
    /// Accepted iterations, in order.
    pub iterations: Vec<Iteration>,
    /// Why it stopped.
    pub termination: Termination,
    /// Readings used.
    pub readings: usize,
    /// Parameters estimated.
    pub parameters: usize,
}

/// Serializes an estimator as its [`Estimator::long_name`].
fn long_name<S: serde::Serializer>(e: &Estimator, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(e.long_name())
}

impl Summary {
    /// A summary of `iterations` from `initial_cost` over `readings` readings
    /// and `parameters` estimated parameters.
    pub(crate) fn new(
        estimator: Estimator,
        initial_cost: f64,
        iterations: Vec<Iteration>,
        termination: Termination,
        readings: usize,
        parameters: usize,
    ) -> Summary {
        Summary {
            estimator,
            initial_cost,
            initial_rms: (2.0 * initial_cost / readings as f64).sqrt(),
            iterations,
            termination,
            readings,
            parameters,
        }
    }

    /// Final RMS residual.
    pub fn final_rms(&self) -> f64 {
        self.iterations.last().map_or(self.initial_rms, |i| i.rms)
    }

    /// The full report, one line per iteration.
    pub fn report(&self) -> String {
        let mut s = format!(
            "{}: {} parameters from {} readings\n",
            self.estimator.describe(),
            self.parameters,
            self.readings
        );
        s += &format!(
            "{:>4}  {:>12}  {:>12}  {:>11}  {:>9}  {:>4}\n",
            "iter", "cost [m²]", "RMS [m]", "step", "damping", "kept"
        );
        s += &format!(
            "{:>4}  {:>12.4e}  {:>12.4e}\n",
            0, self.initial_cost, self.initial_rms
        );
        for (k, it) in self.iterations.iter().enumerate() {
            s += &format!(
                "{:>4}  {:>12.4e}  {:>12.4e}  {:>11.3e}  {:>9.1e}  {:>4}{}\n",
                k + 1,
                it.cost,
                it.rms,
                it.step_norm,
                it.damping,
                it.kept,
                if it.rejected > 0 {
                    format!("  ({} rejected)", it.rejected)
                } else {
                    String::new()
                }
            );
        }
        s += &format!("stopped: {}\n", self.termination.describe());
        s
    }
}

/// The identified model and what is known of its precision.
#[derive(Debug, Clone, Serialize)]
pub struct Estimate {
    /// The full parameter vector: estimated subset, the rest at nominal.
    pub params: DVector<f64>,
    /// The layout of `params`: the model's it was estimated with (with any
    /// sensor gains or joint compliances; see [`Model::with_extensions`]).
    #[serde(skip)]
    pub layout: ParamLayout,
    /// Indices of the estimated parameters.
    pub subset: Vec<usize>,
    /// Estimated reading noise σ̂ = √(2·cost / (m − p)), m.
    pub noise_sigma: f64,
    /// Covariance σ̂²(JᵀJ)⁻¹ of the estimated parameters (subset order).
    pub covariance: DMatrix<f64>,
    /// Standard deviations (subset order).
    pub std_dev: DVector<f64>,
    /// Correlation matrix (subset order).
    pub correlation: DMatrix<f64>,
    /// The solver's summary.
    pub summary: Summary,
}

/// One parameter of an identification: its values, its σ if estimated,
/// and why it was estimated or held ([`crate::identify::selection::Choice`]:
/// status, prior, predicted σ, the null direction of a gauge-held one).
#[derive(Debug, Clone, Serialize)]
pub struct ParameterRow {
    /// Name.
    pub name: String,
    /// Nominal value (SI).
    pub nominal: f64,
    /// Estimate (SI); a held parameter's is where the estimator started
    /// (nominal, or a tracker's registered pose).
    pub estimate: f64,
    /// Standard deviation of the estimate (SI), from its covariance: the
    /// posterior σ of the EKFs, σ̂²(JᵀJ)⁻¹ of Newton–Raphson; `None` where held.
    pub sigma: Option<f64>,
    /// Status, prior and predicted σ.
    #[serde(flatten)]
    pub choice: Choice,
}

impl Estimate {
    /// Every parameter of `model` by name, in vector order, with its
    /// nominal value, estimate, σ and `selection`'s choice for it.
    pub(crate) fn parameters(&self, model: &Model, selection: &Selection) -> Vec<ParameterRow> {
        let nominal = model.nominal_params();
        (0..model.n_params())
            .map(|i| ParameterRow {
                name: model.names()[i].clone(),
                nominal: nominal[i],
                estimate: self.params[i],
                sigma: self
                    .subset
                    .iter()
                    .position(|&j| j == i)
                    .map(|k| self.std_dev[k]),
                choice: selection.parameters[i].clone(),
            })
            .collect()
    }
}

/// Residuals `measured − model` at `x`; NaN where a reading was not taken.
pub(crate) fn residuals<Q: AsRef<[f64]>>(
    model: &Model,
    x: &DVector<f64>,
    data: &Measurements<Q>,
) -> DVector<f64> {
    let n = model.n_readings();
    let mut e = DVector::zeros(data.readings.len());
    for (k, q) in data.poses.iter().enumerate() {
        for (i, r) in readings(model, x, q.as_ref()).into_iter().enumerate() {
            e[k * n + i] = data.readings[k * n + i] - r;
        }
    }
    e
}

/// Identifies the parameters `subset` from nominal; the others stay at nominal.
pub fn newton_raphson<Q: AsRef<[f64]>>(
    model: &Model,
    data: &Measurements<Q>,
    subset: &[usize],
    options: &NewtonOptions,
) -> Result<Estimate> {
    newton_raphson_from(model, &model.nominal_params(), data, subset, options)
}

/// Identifies the parameters `subset` starting from `start`.
pub fn newton_raphson_from<Q: AsRef<[f64]>>(
    model: &Model,
    start: &DVector<f64>,
    data: &Measurements<Q>,
    subset: &[usize],
    options: &NewtonOptions,
) -> Result<Estimate> {
    data.validate(model)?;
    let weights = Weights::of(model, data);
    let m = weights.as_ref().map_or(data.readings.len(), Weights::seen);
    let p = subset.len();
    if p == 0 || m < p {
        return Err(Error::unidentifiable(format!(
            "cannot estimate {p} parameters from {m} readings: expected at least one parameter and no fewer readings than parameters"
        )));
    }
    if let Some(&i) = subset.iter().find(|&&i| i >= model.n_params()) {
        return Err(Error::input(format!("parameter index {i} is out of range")));
    }
    let mut x = start.clone();
    let measured = match &weights {
        Some(w) => DVector::from_vec(w.whiten_all(data.readings)),
        None => DVector::from_column_slice(data.readings),
    };
    let w = weights.as_ref();
    // A trial is evaluated with its Jacobian, so an accepted step needs no
    // second pass over the poses (a rejected one, rare, wastes it).
    let at0 = Stacked::at(model, &x, data.poses, subset, w);
    let mut e = &measured - &at0.r;
    let mut cost = 0.5 * e.norm_squared();
    let initial_cost = cost;
    let mut iterations = Vec::new();
    let mut termination = Termination::MaxIterations;
    let mut damping = 0.0;
    let floor = rounding_floor(&measured);
    let (mut scale, mut normal) = Normal::at(&at0, &e, options.truncation);

    'outer: for _ in 0..options.max_iterations {
        let mut rejected = 0;
        loop {
            let z = normal.step(damping);
            let step_norm = z.norm();
            // An undamped step below the tolerance is the Gauss–Newton fixed
            // point reached: stop before paying for its trial (Ceres' test,
            // on the step it would take).
            if damping == 0.0
                && step_norm
                    <= options.parameter_tolerance
                        * (scaled_norm(&x, subset, &scale) + options.parameter_tolerance)
            {
                termination = Termination::ParameterTolerance;
                break 'outer;
            }
            let mut trial = x.clone();
            for (k, &i) in subset.iter().enumerate() {
                trial[i] += z[k] / scale[k];
            }
            let at_trial = Stacked::at(model, &trial, data.poses, subset, w);
            let e_trial = &measured - &at_trial.r;
            let trial_cost = 0.5 * e_trial.norm_squared();
            if trial_cost < cost {
                let decrease = cost - trial_cost;
                x = trial;
                e = e_trial;
                iterations.push(Iteration {
                    cost: trial_cost,
                    rms: (2.0 * trial_cost / m as f64).sqrt(),
                    step_norm,
                    damping,
                    rejected,
                    kept: normal.kept(),
                });
                let old = cost;
                cost = trial_cost;
                damping = if damping > 0.0 { damping / 10.0 } else { 0.0 };
                let x_norm = scaled_norm(&x, subset, &scale);
                // The normal equations at the new point: for the next step,
                // or for the covariance if this one was the last.
                (scale, normal) = Normal::at(&at_trial, &e, options.truncation);
                if decrease <= options.function_tolerance * old {
                    termination = Termination::FunctionTolerance;
                    break 'outer;
                }
                if step_norm <= options.parameter_tolerance * (x_norm + options.parameter_tolerance)
                {
                    termination = Termination::ParameterTolerance;
                    break 'outer;
                }
                if cost <= floor {
                    termination = Termination::RoundingLevel;
                    break 'outer;
                }
                break;
            }
            // The model's own prediction of the decrease is below rounding: we are at the floor.
            if normal.predicted_decrease(&z) <= floor || rejected >= 12 {
                termination = Termination::RoundingLevel;
                break 'outer;
            }
            rejected += 1;
            damping = if damping == 0.0 {
                1e-6 * normal.largest()
            } else {
                damping * 10.0
            };
        }
    }

    // Covariance at the solution, from the scaled normal matrix at `x`.
    let dof = (m - p).max(1) as f64;
    let noise_sigma = (2.0 * cost / dof).sqrt();
    let inv = normal.inverse();
    let covariance = DMatrix::from_fn(p, p, |a, b| {
        noise_sigma.powi(2) * inv[(a, b)] / (scale[a] * scale[b])
    });
    let (std_dev, correlation) = std_and_correlation(&covariance);
    Ok(Estimate {
        params: x,
        layout: model.layout,
        subset: subset.to_vec(),
        noise_sigma,
        covariance,
        std_dev,
        correlation,
        summary: Summary::new(
            Estimator::NewtonRaphson,
            initial_cost,
            iterations,
            termination,
            m,
            p,
        ),
    })
}

/// The norm of `x`'s `subset` entries scaled by `scale`.
fn scaled_norm(x: &DVector<f64>, subset: &[usize], scale: &DVector<f64>) -> f64 {
    subset
        .iter()
        .enumerate()
        .map(|(k, &i)| (x[i] * scale[k]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Standard deviations and the correlation matrix of a covariance.
pub(crate) fn std_and_correlation(cov: &DMatrix<f64>) -> (DVector<f64>, DMatrix<f64>) {
    let p = cov.nrows();
    let std_dev = DVector::from_fn(p, |a, _| cov[(a, a)].max(0.0).sqrt());
    let correlation = DMatrix::from_fn(p, p, |a, b| {
        let d = std_dev[a] * std_dev[b];
        if d > 0.0 { cov[(a, b)] / d } else { 0.0 }
    });
    (std_dev, correlation)
}

/// Cost below which residuals are rounding noise: a few ulps of each reading.
fn rounding_floor(measured: &DVector<f64>) -> f64 {
    let ulp = measured.iter().fold(1e-3f64, |a, r| a.max(r.abs())) * f64::EPSILON;
    0.5 * measured.len() as f64 * (16.0 * ulp).powi(2)
}

/// The scaled normal equations `JᵀJ z = Jᵀe` at one point, for cheap LM retries.
///
/// The step is the truncated-SVD one: with `JᵀJ = V Λ Vᵀ` (the eigenvectors
/// of `JᵀJ` are the right singular vectors of `J`, `λ = σ²`),
/// `z = V diag(1/(λ+μ)) Vᵀ Jᵀe` over the kept `σ`. When no `σ` can be
/// dropped, that is the Gauss–Newton step `(JᵀJ)⁻¹Jᵀe`, which a Cholesky
/// factor gives at a fraction of an eigen-decomposition's cost; the
/// eigenpairs are computed only when something may be truncated, or when a
/// rejected step needs the spectrum for its damping. Columns are unit-scaled
/// (`JᵀJ`'s entries divided by the columns' norms, as scaling `J` first
/// would give to rounding), which keeps κ(J) near 1e3 on the shipped rigs, so
/// forming `JᵀJ` loses nothing that the 1e-8 truncation would keep.
struct Normal {
    a: DMatrix<f64>,
    g: DVector<f64>,
    truncation: f64,
    /// `JᵀJ`'s factor, when nothing is provably truncated.
    chol: Option<Cholesky<f64, Dyn>>,
    spectrum: OnceCell<Spectrum>,
}

/// `JᵀJ`'s eigenpairs and what the truncation keeps of them.
struct Spectrum {
    eigen: SymmetricEigen<f64, Dyn>,
    vt_g: DVector<f64>,
    largest: f64,
    kept: usize,
    cut: f64,
}

impl Normal {
    /// The normal equations of the Jacobian columns in `at`, unit-scaled, and
    /// residuals `e`; returns the column scales with them.
    fn at(at: &Stacked, e: &DVector<f64>, truncation: f64) -> (DVector<f64>, Normal) {
        let (mut a, mut g) = at.equations(e);
        let p = g.len();
        // The columns' norms, from JᵀJ's diagonal; scaling its entries is
        // scaling the columns before the product, to rounding.
        let scale = DVector::from_fn(p, |k, _| {
            let d = a[(k, k)].sqrt();
            if d > 0.0 { d } else { 1.0 }
        });
        let inv = scale.map(|s| 1.0 / s);
        for j in 0..p {
            g[j] *= inv[j];
            for i in 0..p {
                a[(i, j)] *= inv[i] * inv[j];
            }
        }
        // The cut is truncation²·λ_max ≤ truncation²·tr(A) = c; A − c·I
        // positive definite means every eigenvalue is above c, so none is cut
        // (a test as exact as the computed eigenvalues it stands in for).
        let c = truncation * truncation * a.trace();
        let mut shifted = a.clone();
        for i in 0..p {
            shifted[(i, i)] -= c;
        }
        let clear = shifted.cholesky().is_some();
        let chol = if clear { a.clone().cholesky() } else { None };
        let normal = Normal {
            a,
            g,
            truncation,
            chol,
            spectrum: OnceCell::new(),
        };
        (scale, normal)
    }

    fn spectrum(&self) -> &Spectrum {
        self.spectrum.get_or_init(|| {
            // Non-finite equations (a diverged step) keep no direction: a
            // zero step, where nalgebra's own decomposition would loop.
            let p = self.g.len();
            let eigen = crate::linalg::symmetric_eigen(self.a.clone()).unwrap_or(SymmetricEigen {
                eigenvectors: DMatrix::identity(p, p),
                eigenvalues: DVector::zeros(p),
            });
            let largest = eigen.eigenvalues.max();
            let cut = (self.truncation * self.truncation) * largest;
            let kept = eigen.eigenvalues.iter().filter(|&&l| l > cut).count();
            let vt_g = eigen.eigenvectors.tr_mul(&self.g);
            Spectrum {
                eigen,
                vt_g,
                largest,
                kept,
                cut,
            }
        })
    }

    /// The largest eigenvalue of `JᵀJ`.
    fn largest(&self) -> f64 {
        self.spectrum().largest
    }

    /// Singular values kept in the step.
    fn kept(&self) -> usize {
        match &self.chol {
            Some(_) => self.g.len(),
            None => self.spectrum().kept,
        }
    }

    fn step(&self, damping: f64) -> DVector<f64> {
        if let (Some(chol), 0.0) = (&self.chol, damping) {
            return chol.solve(&self.g);
        }
        let s = self.spectrum();
        let w = DVector::from_fn(s.vt_g.len(), |i, _| {
            let l = s.eigen.eigenvalues[i];
            if l > s.cut {
                s.vt_g[i] / (l + damping)
            } else {
                0.0
            }
        });
        &s.eigen.eigenvectors * w
    }

    /// `(JᵀJ)⁻¹` over the kept eigenpairs (the truncated pseudo-inverse).
    fn inverse(&self) -> DMatrix<f64> {
        if let Some(chol) = &self.chol {
            return chol.inverse();
        }
        let s = self.spectrum();
        let v = &s.eigen.eigenvectors;
        let w = DVector::from_fn(s.vt_g.len(), |i, _| {
            let l = s.eigen.eigenvalues[i];
            if l > s.cut { 1.0 / l } else { 0.0 }
        });
        v * DMatrix::from_diagonal(&w) * v.transpose()
    }

    /// The linear model's cost decrease for step `z`: `gᵀz − ½ zᵀJᵀJz`.
    fn predicted_decrease(&self, z: &DVector<f64>) -> f64 {
        self.g.dot(z) - 0.5 * z.dot(&(&self.a * z))
    }
}
