//! The identifier from Python: identifiability, identification (N-R and
//! the EKFs) through wirecal's front door, and the predicted accuracy.

use crate::arrays::{self, Floats};
use crate::errors::{Res, argument};
use crate::model::PyModel;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use wirecal::Error;
use wirecal::bench::PhysicsConfig;
use wirecal::design::predict::{self as design_predict, NoiseBudget, Prediction};
use wirecal::identify::{
    self as front_door, Analysis, Estimator, Identification, Priority, Settings, Summary,
};
use wirecal::kinematics;
use wirecal::model::poses::Pose;

/// The settings of the keyword arguments every identification takes.
fn settings(
    model: &wirecal::model::Model,
    estimator: &str,
    priority: Option<&str>,
    rtol: Option<f64>,
    noise_sigma: Option<f64>,
    prior_sigma: Option<&Floats<'_>>,
    max_iterations: Option<usize>,
) -> Res<Settings> {
    let mut s = Settings {
        estimator: estimator
            .parse::<Estimator>()
            .map_err(|e| e.with_place("estimator"))?,
        ..Settings::default()
    };
    if let Some(p) = priority {
        let p: Priority = p.parse().map_err(|e: Error| e.with_place("priority"))?;
        // A name the model lacks is refused here, with the argument's name.
        p.tiers(model).map_err(|e| e.with_place("priority"))?;
        s.priority = p;
    }
    if let Some(r) = rtol {
        if !(r.is_finite() && r > 0.0 && r < 1.0) {
            return Err(argument(
                "rtol",
                format!("expected a relative tolerance in (0, 1), found {r}"),
            ));
        }
        s.rtol = r;
    }
    if let Some(n) = noise_sigma {
        if !(n.is_finite() && n >= 0.0) {
            return Err(argument(
                "noise_sigma",
                format!("expected a finite σ ≥ 0, m, found {n}"),
            ));
        }
        s.noise_sigma = Some(n);
    }
    if let Some(p) = prior_sigma {
        let p = arrays::vector(
            "prior_sigma",
            p,
            model.n_params(),
            "prior σ (model.names order, SI units)",
        )?;
        if let Some(i) = p.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(argument(
                "prior_sigma",
                format!(
                    "expected finite σ > 0, found {} for `{}`",
                    p[i],
                    model.names()[i]
                ),
            ));
        }
        s.prior_sigma = Some(p);
    }
    if let Some(n) = max_iterations {
        if n == 0 {
            return Err(argument(
                "max_iterations",
                "expected at least 1 iteration, found 0",
            ));
        }
        s.newton.max_iterations = n;
    }
    Ok(s)
}

/// What a pose set can identify: the identifiability analysis at nominal.
#[pyclass(name = "Analysis", module = "wirecal", frozen)]
pub struct PyAnalysis {
    inner: Analysis,
}

#[pymethods]
impl PyAnalysis {
    /// Poses analysed.
    #[getter]
    fn poses(&self) -> usize {
        self.inner.poses
    }

    /// Rows of the Jacobian (poses × readings a pose).
    #[getter]
    fn readings(&self) -> usize {
        self.inner.readings
    }

    /// Every parameter's name, in vector order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.names.clone()
    }

    /// Numerical rank of the (column-scaled) identification Jacobian.
    #[getter]
    fn rank(&self) -> usize {
        self.inner.rank
    }

    /// The relative rank tolerance used.
    #[getter]
    fn rtol(&self) -> f64 {
        self.inner.rtol
    }

    /// σ_rank / σ_(rank+1): how clear-cut the rank is (inf at full rank).
    #[getter]
    fn gap(&self) -> f64 {
        self.inner.gap
    }

    /// Singular values of the column-scaled Jacobian, descending.
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::out_slice(py, &self.inner.singular_values)
    }

    /// The null space, named: one dict per missing rank, `gauge`
    /// (`world_frame`, `gripper_frame` or `other`), `terms` ([name,
    /// coefficient] pairs, SI, the first a parameter held) and `text`.
    #[getter]
    fn null_space<'py>(&self, py: Python<'py>) -> Res<Vec<Bound<'py, PyAny>>> {
        self.inner
            .null_space
            .iter()
            .map(|c| {
                let d = arrays::to_py(py, c)?;
                d.set_item("text", c.to_string())?;
                Ok(d)
            })
            .collect()
    }

    /// The identifiable subset's names, in selection order.
    #[getter]
    fn selected(&self) -> Vec<String> {
        self.inner
            .selected_names()
            .into_iter()
            .map(String::from)
            .collect()
    }

    /// The identifiable subset's indices, in selection order.
    #[getter]
    fn selected_indices(&self) -> Vec<usize> {
        self.inner.selected.clone()
    }

    /// The parameters held at nominal (the gauge), by name.
    #[getter]
    fn fixed(&self) -> Vec<String> {
        self.inner
            .fixed_names()
            .into_iter()
            .map(String::from)
            .collect()
    }

    /// The parameters held at nominal, by index.
    #[getter]
    fn fixed_indices(&self) -> Vec<usize> {
        self.inner.fixed.clone()
    }

    /// Observability indices O1–O5 and the condition number of the subset.
    #[getter]
    fn observability<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        arrays::to_py(py, &self.inner.observability)
    }

    /// Everything, as `report.json`'s `identifiability` spells it.
    fn to_dict<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        arrays::to_py(py, &self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "Analysis(rank {} of {}, {} poses, held: {})",
            self.inner.rank,
            self.inner.names.len(),
            self.inner.poses,
            self.inner.fixed_names().join(" ")
        )
    }
}

/// What `poses` (shape (n, N), rad) can identify of `model`: the
/// identifiability analysis at nominal (rank, named null space, the
/// identifiable subset by `priority`, observability). Needs no readings.
#[pyfunction]
#[pyo3(signature = (model, poses, *, priority=None, rtol=None))]
pub fn identifiability(
    py: Python<'_>,
    model: &PyModel,
    poses: Floats<'_>,
    priority: Option<&str>,
    rtol: Option<f64>,
) -> Res<PyAnalysis> {
    let m = &model.inner;
    let p = arrays::poses("poses", &poses, m)?;
    let s = settings(m, "nr", priority, rtol, None, None, None)?;
    let inner = py.detach(|| front_door::identifiable(m, &p.poses, &s))?;
    Ok(PyAnalysis { inner })
}

/// How the solver went: iterations, costs, why it stopped.
#[pyclass(name = "Summary", module = "wirecal", frozen)]
pub struct PySummary {
    inner: Summary,
}

#[pymethods]
impl PySummary {
    /// `newton_raphson`, `iterated_ekf` or `one_pass_ekf`.
    #[getter]
    fn algorithm(&self) -> Res<String> {
        // The summary's own spelling (its serde `algorithm`), not the estimator's `nr`.
        let v = serde_json::to_value(&self.inner)
            .map_err(|e| Error::output("JSON encoding failed", e))?;
        Ok(v["algorithm"].as_str().unwrap_or_default().to_string())
    }

    /// ½‖residual‖² at the start (nominal), m².
    #[getter]
    fn initial_cost(&self) -> f64 {
        self.inner.initial_cost
    }

    /// RMS residual at the start, m.
    #[getter]
    fn initial_rms(&self) -> f64 {
        self.inner.initial_rms
    }

    /// RMS residual at the end, m.
    #[getter]
    fn final_rms(&self) -> f64 {
        self.inner.final_rms()
    }

    /// The accepted iterations, one dict each (cost, rms, step_norm,
    /// damping, rejected, kept).
    #[getter]
    fn iterations<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        arrays::to_py(py, &self.inner.iterations)
    }

    /// Why it stopped: `function_tolerance`, `parameter_tolerance`,
    /// `rounding_level` or `max_iterations`.
    #[getter]
    fn termination<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        arrays::to_py(py, &self.inner.termination)
    }

    /// False when the iteration cap was reached.
    #[getter]
    fn converged(&self) -> bool {
        self.inner.termination.converged()
    }

    /// Readings used.
    #[getter]
    fn readings(&self) -> usize {
        self.inner.readings
    }

    /// Parameters estimated.
    #[getter]
    fn parameters(&self) -> usize {
        self.inner.parameters
    }

    /// The full report, one line per iteration (what `wirecal` prints).
    fn report(&self) -> String {
        self.inner.report()
    }

    /// Everything, as `report.json`'s `summary` spells it.
    fn to_dict<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        arrays::to_py(py, &self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "Summary({}: {} iterations, RMS {:.4e} → {:.4e} m, {})",
            self.inner.estimator.label(),
            self.inner.iterations.len(),
            self.inner.initial_rms,
            self.inner.final_rms(),
            self.inner.termination.describe()
        )
    }
}

/// An identification: the estimate, its σ and covariance, the solver's
/// summary, the analysis that chose the subset, and the residuals.
#[pyclass(name = "Identification", module = "wirecal", frozen)]
pub struct PyIdentification {
    model: Py<PyModel>,
    poses: Vec<Pose>,
    readings: Vec<f64>,
    inner: Identification,
}

impl PyIdentification {
    /// measured − model at parameters `x`, (n, n_readings).
    fn residuals_at<'py>(
        &self,
        py: Python<'py>,
        x: &nalgebra::DVector<f64>,
    ) -> Bound<'py, PyArray2<f64>> {
        let model = &self.model.get().inner;
        let m = model.n_readings();
        let e: Vec<f64> = self
            .poses
            .iter()
            .enumerate()
            .flat_map(|(k, q)| {
                let r = kinematics::readings(model, x, q);
                (0..m)
                    .map(move |i| self.readings[k * m + i] - r[i])
                    .collect::<Vec<_>>()
            })
            .collect();
        arrays::out_rows(py, e, m)
    }
}

#[pymethods]
impl PyIdentification {
    /// The model identified.
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }

    /// The full parameter vector: the estimated subset, the rest at nominal
    /// (model.names order, SI units).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::out_vector(py, &self.inner.estimate.params)
    }

    /// The estimated parameters' names, in subset order.
    #[getter]
    fn subset(&self) -> Vec<String> {
        let names = self.model.get().inner.names();
        self.inner
            .estimate
            .subset
            .iter()
            .map(|&i| names[i].clone())
            .collect()
    }

    /// The estimated parameters' indices in the vector, in subset order.
    #[getter]
    fn subset_indices(&self) -> Vec<usize> {
        self.inner.estimate.subset.clone()
    }

    /// σ of each estimated parameter, subset order (SI).
    #[getter]
    fn sigma<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::out_vector(py, &self.inner.estimate.std_dev)
    }

    /// Covariance of the estimated parameters, subset order.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::out_matrix(py, &self.inner.estimate.covariance)
    }

    /// Correlations of the estimated parameters, subset order.
    #[getter]
    fn correlation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::out_matrix(py, &self.inner.estimate.correlation)
    }

    /// The reading noise σ̂ the residuals give, √(2·cost / (m − p)), m.
    #[getter]
    fn noise_sigma(&self) -> f64 {
        self.inner.estimate.noise_sigma
    }

    /// The solver's summary.
    #[getter]
    fn summary(&self) -> PySummary {
        PySummary {
            inner: self.inner.estimate.summary.clone(),
        }
    }

    /// The identifiability analysis that chose the subset.
    #[getter]
    fn analysis(&self) -> PyAnalysis {
        PyAnalysis {
            inner: self.inner.analysis.clone(),
        }
    }

    /// Every parameter, one dict each, as `report.json`'s `parameters`:
    /// name, nominal, estimate, sigma, prior, predicted_sigma, status
    /// (identified, held_gauge, held_weak) and held_by.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        arrays::to_py(py, &self.inner.parameters)
    }

    /// measured − model readings at the estimate, shape (n, n_readings), m.
    #[getter]
    fn residuals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.residuals_at(py, &self.inner.estimate.params)
    }

    /// measured − model readings at nominal (before), shape (n, n_readings), m.
    #[getter]
    fn residuals_before<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.residuals_at(py, &self.model.get().inner.nominal_params())
    }

    /// The readings the identified model predicts at joint angles `q`
    /// (shape (N,) or (n, N)), m.
    fn predict<'py>(&self, py: Python<'py>, q: Floats<'py>) -> Res<Bound<'py, PyAny>> {
        let model = &self.model.get().inner;
        let p = arrays::poses("q", &q, model)?;
        let x = &self.inner.estimate.params;
        let r = p
            .poses
            .iter()
            .map(|q| kinematics::readings(model, x, q))
            .collect();
        Ok(arrays::out_per_pose(py, r, p.single))
    }

    fn __repr__(&self) -> String {
        let s = &self.inner.estimate.summary;
        format!(
            "Identification({}: {} parameters from {} poses, RMS residual {:.4e} → {:.4e} m, {})",
            s.estimator.label(),
            self.inner.estimate.subset.len(),
            self.poses.len(),
            s.initial_rms,
            s.final_rms(),
            if s.termination.converged() {
                "converged"
            } else {
                "NOT converged"
            }
        )
    }
}

/// Identifies `model`'s parameters from `readings` (shape (n, n_readings)
/// or flat, m: wire readings, or a tracker's reflector points x y z) taken
/// at `poses` (shape (n, N), commanded joint angles, rad), through wirecal's
/// front door: the identifiability analysis of the poses chooses the subset
/// (`priority`, `rtol`), `estimator` (`nr` Newton–Raphson, `ekf` the
/// iterated EKF, `ekf1` the one-pass EKF) estimates it from nominal, the
/// rest stays at nominal. The EKFs assume reading noise `noise_sigma` (m)
/// and per-parameter prior σ `prior_sigma`. A NaN reading is one not taken
/// (a reflector the tracker did not see): it weighs nothing; every pose
/// needs one reading taken, and an infinite reading is refused.
#[pyfunction]
#[pyo3(signature = (model, poses, readings, *, estimator="nr", priority=None, rtol=None, noise_sigma=None, prior_sigma=None, max_iterations=None))]
#[allow(clippy::too_many_arguments)]
pub fn identify(
    py: Python<'_>,
    model: Bound<'_, PyModel>,
    poses: Floats<'_>,
    readings: Floats<'_>,
    estimator: &str,
    priority: Option<&str>,
    rtol: Option<f64>,
    noise_sigma: Option<f64>,
    prior_sigma: Option<Floats<'_>>,
    max_iterations: Option<usize>,
) -> Res<PyIdentification> {
    let m = &model.get().inner;
    let p = arrays::poses("poses", &poses, m)?.poses;
    let r = arrays::readings("readings", &readings, p.len(), m)?;
    let s = settings(
        m,
        estimator,
        priority,
        rtol,
        noise_sigma,
        prior_sigma.as_ref(),
        max_iterations,
    )?;
    let inner = py.detach(|| front_door::identify(m, &p, &r, &s))?;
    Ok(PyIdentification {
        model: model.unbind(),
        poses: p,
        readings: r,
        inner,
    })
}

/// A predicted accuracy after calibration, from the nominal model alone.
#[pyclass(name = "Prediction", module = "wirecal", frozen)]
pub struct PyPrediction {
    model: Py<PyModel>,
    inner: Prediction,
}

#[pymethods]
impl PyPrediction {
    /// The estimated subset's names, as `identify` chooses it: the
    /// identifiable one less the parameters the noise would determine worse
    /// than their prior.
    #[getter]
    fn subset(&self) -> Vec<String> {
        let names = self.model.get().inner.names();
        self.inner
            .subset()
            .iter()
            .map(|&i| names[i].clone())
            .collect()
    }

    /// The parameters held as weak: nominal in the estimate, off by their
    /// prior σ in the truth.
    #[getter]
    fn held(&self) -> Vec<String> {
        let names = self.model.get().inner.names();
        self.inner
            .held()
            .iter()
            .map(|&i| names[i].clone())
            .collect()
    }

    /// The predicted covariance of the errors of `subset` then `held` (SI).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::out_matrix(py, self.inner.covariance())
    }

    /// The predicted figures on the calibration set: poses, e_t, e_spos,
    /// e_srot, e_spos_floor, e_srot_floor (m, rad).
    #[getter]
    fn calibration<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        arrays::to_py(py, &self.inner.calibration())
    }

    /// The same on the control set, or None.
    #[getter]
    fn control<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        arrays::to_py(py, &self.inner.control())
    }

    /// The predicted errors at joint angles `q` (shape (N,)), m and rad:
    /// position, rotation, and the robot's own floor_position, floor_rotation.
    fn at<'py>(&self, py: Python<'py>, q: Floats<'py>) -> Res<Bound<'py, PyAny>> {
        let model = &self.model.get().inner;
        let p = arrays::poses("q", &q, model)?;
        if !p.single {
            return Err(argument(
                "q",
                format!(
                    "expected one joint vector, shape ({},): use over() for many",
                    model.n_joints()
                ),
            ));
        }
        arrays::to_py(py, &self.inner.at(&self.model.get().inner, &p.poses[0]))
    }

    /// The RMS of the predicted errors over `poses` (shape (n, N)).
    fn over<'py>(&self, py: Python<'py>, poses: Floats<'py>) -> Res<Bound<'py, PyAny>> {
        let p = arrays::poses("poses", &poses, &self.model.get().inner)?;
        arrays::to_py(py, &self.inner.over(&self.model.get().inner, &p.poses))
    }
}

/// A joint figure of `model`: a float for every joint, or one per joint
/// (rad; m for a prismatic joint).
fn per_joint(
    name: &str,
    v: Option<Floats<'_>>,
    default: Vec<f64>,
    model: &wirecal::model::Model,
) -> Res<Vec<f64>> {
    let Some(v) = v else { return Ok(default) };
    let a = v.as_array();
    let n = model.n_joints();
    match a.shape() {
        [] => Ok(vec![a.iter().copied().next().unwrap_or_default(); n]),
        [k] if *k == n => Ok(a.iter().copied().collect()),
        s => Err(argument(
            name,
            format!(
                "expected one figure or {n} (one per joint of robot `{}`), rad (m for a prismatic joint), found shape {s:?}",
                model.robot().name
            ),
        )),
    }
}

/// Predicts the accuracy of calibrating `model` on `calibration` poses
/// (and on `control` poses, if given) from the nominal model alone: the
/// first-order covariance of the identifiable subset under the noise
/// budget, propagated to the gripper after the evaluation's alignment.
/// The budget defaults to the rig's sensors and the bench's default
/// physics: `reading_sigma` (m), `resolution` (m), `compensation_residual`
/// (m), `joint_sigma` and `lost_motion` (rad, m for a prismatic joint; one
/// figure or one per joint of the model).
#[pyfunction]
#[pyo3(signature = (model, calibration, control=None, *, reading_sigma=None, resolution=None, compensation_residual=0.0, joint_sigma=None, lost_motion=None, priority=None, rtol=None))]
#[allow(clippy::too_many_arguments)]
pub fn predict(
    py: Python<'_>,
    model: Bound<'_, PyModel>,
    calibration: Floats<'_>,
    control: Option<Floats<'_>>,
    reading_sigma: Option<f64>,
    resolution: Option<f64>,
    compensation_residual: f64,
    joint_sigma: Option<Floats<'_>>,
    lost_motion: Option<Floats<'_>>,
    priority: Option<&str>,
    rtol: Option<f64>,
) -> Res<PyPrediction> {
    let m = &model.get().inner;
    let cal = arrays::poses("calibration", &calibration, m)?.poses;
    let ctl = match &control {
        Some(c) => arrays::poses("control", c, m)?.poses,
        None => Vec::new(),
    };
    let base = NoiseBudget::from_bench(
        &m.rig().hardware,
        &PhysicsConfig::for_robot(m.robot()),
        compensation_residual,
    );
    let budget = NoiseBudget {
        reading_sigma: reading_sigma.unwrap_or(base.reading_sigma),
        resolution: resolution.unwrap_or(base.resolution),
        joint_sigma: per_joint("joint_sigma", joint_sigma, base.joint_sigma.clone(), m)?,
        lost_motion: per_joint("lost_motion", lost_motion, base.lost_motion.clone(), m)?,
        ..base
    };
    let s = settings(m, "nr", priority, rtol, None, None, None)?;
    let inner = py.detach(|| design_predict::predict(m, &cal, &ctl, &budget, &s))?;
    Ok(PyPrediction {
        model: model.unbind(),
        inner,
    })
}
