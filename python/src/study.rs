//! Scenarios and logs: a run as `wirecal run` does it (its folder, its
//! report as a dict), a log read back into poses and readings, a
//! scenario's identification settings.

use crate::arrays::{self, to_py};
use crate::errors::{Failure, Res, argument};
use crate::model::PyModel;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use wirecal::log::{Replay, WindowOptions, replay_file};
use wirecal::sensor::compensation::{self, Compensation};
use wirecal::study::run_folder::{self, Viz};
use wirecal::study::scenario::{self, Loaded};
use wirecal::study::{Progress, Show, Silent};
use wirecal::study::{pipeline, replay};
use wirecal::{Error, ErrorKind};

/// `set` as `KEY=VALUE` overrides: a list of such strings, or a dict whose
/// values are written as TOML (numbers, booleans, strings, lists).
fn overrides(py: Python<'_>, set: Option<&Bound<'_, PyAny>>) -> Res<Vec<String>> {
    let Some(set) = set else {
        return Ok(Vec::new());
    };
    if let Ok(d) = set.cast::<PyDict>() {
        let dumps = py.import("json")?.getattr("dumps")?;
        return d
            .iter()
            .map(|(k, v)| Ok(format!("{}={}", k.str()?, dumps.call1((v,))?.str()?)))
            .collect();
    }
    set.extract::<Vec<String>>().map_err(|_| {
        argument(
            "set",
            "expected overrides as a dict {\"poses.count\": 30} or a list of \"KEY=VALUE\" strings",
        )
    })
}

/// The scenario at `path` (None: the embedded default), overridden.
fn load(
    py: Python<'_>,
    path: Option<&Path>,
    set: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
) -> Res<Loaded> {
    let set = overrides(py, set)?;
    if seed.is_some_and(|s| s > i64::MAX as u64) {
        return Err(argument(
            "seed",
            "expected a seed of 0 to 9223372036854775807 (a TOML integer)",
        ));
    }
    Ok(scenario::load(path, &set, seed)?)
}

/// What a run says, kept for Python (printed only if asked).
#[derive(Default)]
struct Kept {
    answer: Mutex<String>,
    notes: Mutex<Vec<String>>,
}

impl Show for Kept {
    fn answer(&self, text: &str) {
        self.answer.lock().expect("not poisoned").push_str(text);
    }
    fn note(&self, line: &str) {
        self.notes
            .lock()
            .expect("not poisoned")
            .push(line.to_string());
    }
    fn aside(&self, line: &str) {
        self.note(line);
    }
    fn bar(&self, _: usize, _: &str) -> Box<dyn Progress> {
        Box::new(Silent)
    }
    fn spinner(&self, _: &str) -> Box<dyn Progress> {
        Box::new(Silent)
    }
}

/// The JSON the run wrote in `out` (`report.json`, or a comparison's
/// `compare.json`) as Python objects.
fn report_of<'py>(py: Python<'py>, out: &Path) -> Res<Bound<'py, PyAny>> {
    let path = ["report.json", "compare.json"]
        .iter()
        .map(|f| out.join(f))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            Error::new(
                ErrorKind::Usage,
                format!("{}: the run wrote no report.json", out.display()),
            )
        })?;
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?)
}

/// Runs a scenario as `wirecal run` does: `scenario` a TOML file (None: the
/// embedded default scenario), `set` overrides (`{"poses.count": 30}` or
/// `["poses.count=30"]`), `seed` the master seed. Writes the run folder
/// `out` (default `out/NAME`, replaced whole and atomically) and returns its
/// `report.json` (a comparison's `compare.json`) as a dict. `check`: a
/// missed expectation raises `CheckError` (its `report` attribute holds the
/// dict); `quick`: fewer sweep trials; `rrd`: the Rerun recording's path
/// (this package is built without Rerun: it warns and writes none);
/// `verbose`: print the answer (as `wirecal run` prints it) and notes.
#[pyfunction]
#[pyo3(signature = (scenario=None, *, set=None, seed=None, out=None, check=false, quick=false, rrd=None, verbose=false))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    scenario: Option<PathBuf>,
    set: Option<Bound<'py, PyAny>>,
    seed: Option<u64>,
    out: Option<PathBuf>,
    check: bool,
    quick: bool,
    rrd: Option<PathBuf>,
    verbose: bool,
) -> Res<Bound<'py, PyAny>> {
    let loaded = load(py, scenario.as_deref(), set.as_ref(), seed)?;
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(&loaded.scenario.name));
    let viz = Viz { rrd, spawn: false };
    let kept = Kept::default();
    let done = py.detach(|| run_folder::run(&loaded, &out, check, quick, None, &viz, &kept));
    if verbose {
        let sys = py.import("sys")?;
        let notes: String = kept
            .notes
            .lock()
            .expect("not poisoned")
            .iter()
            .map(|n| format!("wirecal: {n}\n"))
            .collect();
        sys.getattr("stderr")?.call_method1("write", (notes,))?;
        let answer = kept.answer.lock().expect("not poisoned").clone();
        sys.getattr("stdout")?.call_method1("write", (answer,))?;
    }
    match done {
        Ok(()) => report_of(py, &out),
        Err(e) if e.kind().outputs_stand() => {
            let err: PyErr = Failure::Wirecal(e).into();
            err.value(py).setattr("report", report_of(py, &out)?)?;
            Err(err.into())
        }
        Err(e) => Err(e.into()),
    }
}

/// A scenario file, loaded and overridden: its identification settings and model.
#[pyclass(name = "Scenario", module = "wirecal", frozen)]
pub struct PyScenario {
    loaded: Loaded,
}

#[pymethods]
impl PyScenario {
    /// The scenario's name.
    #[getter]
    fn name(&self) -> &str {
        &self.loaded.scenario.name
    }

    /// The master seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.loaded.scenario.seed
    }

    /// Its text after the overrides and the seed, as a log records it.
    #[getter]
    fn text(&self) -> &str {
        &self.loaded.text
    }

    /// Where it was read from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.loaded.path.clone()
    }

    /// The scenario's nominal model (robot on its rig, sensors, extensions).
    fn model(&self, py: Python<'_>) -> Res<PyModel> {
        let l = &self.loaded;
        Ok(PyModel {
            inner: py.detach(|| pipeline::model(l, &l.scenario.rig))?,
        })
    }

    /// How a run of this scenario identifies `measured` poses of `model`:
    /// `splits` (calibration-set sizes: the first n poses calibrate),
    /// `estimators`, and the keyword arguments of `identify` (`priority`,
    /// `rtol`, `noise_sigma`, `prior_sigma`) a run passes, so that
    /// `identify(model, poses[:n], readings[:n], estimator=e, **s["settings"])`
    /// is the run's identification of split n.
    fn calibration<'py>(
        &self,
        py: Python<'py>,
        model: &PyModel,
        measured: usize,
    ) -> Res<Bound<'py, PyDict>> {
        let spec = pipeline::calibration_spec(&self.loaded.scenario, &model.inner, measured);
        if spec.sensor_gain || spec.joint_compliance {
            return Err(argument(
                "model",
                "this scenario estimates sensor gains or joint compliances: build the model with Model(..., sensor_gain=..., joint_compliance=...) and pass its prior yourself",
            ));
        }
        if self.loaded.scenario.identification.shared_points && model.inner.rig().has_eyelets() {
            return Err(argument(
                "model",
                "this scenario identifies assuming shared points: pass Model(model.robot, model.rig, shared_points=True)",
            ));
        }
        let d = PyDict::new(py);
        let splits: Vec<usize> = if spec.splits.is_empty() {
            vec![measured]
        } else {
            spec.splits.clone()
        };
        d.set_item("splits", splits)?;
        let est: Vec<String> = spec.estimators.iter().map(|e| e.to_string()).collect();
        d.set_item("estimators", est)?;
        let s = PyDict::new(py);
        s.set_item("priority", spec.priority.to_string())?;
        s.set_item("rtol", spec.rtol)?;
        s.set_item("noise_sigma", spec.noise_sigma)?;
        s.set_item(
            "prior_sigma",
            spec.prior_sigma.as_ref().map(|p| arrays::out_vector(py, p)),
        )?;
        s.set_item("max_iterations", spec.newton.max_iterations)?;
        d.set_item("settings", s)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, seed {})",
            self.loaded.scenario.name, self.loaded.scenario.seed
        )
    }
}

/// Loads a scenario file (None: the embedded default) with overrides
/// `set` and `seed`, as `wirecal run` reads it.
#[pyfunction]
#[pyo3(signature = (path=None, *, set=None, seed=None))]
pub fn load_scenario(
    py: Python<'_>,
    path: Option<PathBuf>,
    set: Option<Bound<'_, PyAny>>,
    seed: Option<u64>,
) -> Res<PyScenario> {
    Ok(PyScenario {
        loaded: load(py, path.as_deref(), set.as_ref(), seed)?,
    })
}

/// A log read back: its stationary windows as poses and mean readings, the
/// model it names, and what reading it warned of.
#[pyclass(name = "Log", module = "wirecal", frozen)]
pub struct PyLog {
    replay: Replay,
    model: Py<PyModel>,
}

#[pymethods]
impl PyLog {
    /// The log file.
    #[getter]
    fn file(&self) -> PathBuf {
        self.replay.log.file.clone()
    }

    /// The nominal model the log records (its robot and rig assets).
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }

    /// One joint vector per pose (each window's mean), shape (n, N), rad.
    #[getter]
    fn poses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::out_poses(py, &self.replay.poses, self.replay.log.model.n_joints())
    }

    /// The readings of each pose (window means, compensated if asked),
    /// shape (n, n_readings), m.
    #[getter]
    fn readings<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let m = self.replay.log.model.n_readings();
        arrays::out_rows(py, self.replay.readings.clone(), m)
    }

    /// The true parameter vector of a simulated run (its `/truth` channels), or None.
    #[getter]
    fn truth<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.replay
            .log
            .truth
            .as_ref()
            .map(|t| arrays::out_vector(py, t))
    }

    /// The windows, one dict per pose: start_s, end_s, samples.
    #[getter]
    fn windows<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        to_py(py, &self.replay.windows)
    }

    /// Every joint and wire sample: a dict of `t_s` (k,), `q` (k, 6) and
    /// `readings` (k, n_sensors; empty for a tracker's log).
    #[getter]
    fn samples<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        let s = &self.replay.log.samples;
        let d = PyDict::new(py);
        let t: Vec<f64> = s.iter().map(|x| x.t_ns as f64 * 1e-9).collect();
        d.set_item("t_s", arrays::out_slice(py, &t))?;
        let q: Vec<_> = s.iter().map(|x| x.q).collect();
        d.set_item(
            "q",
            arrays::out_poses(py, &q, self.replay.log.model.n_joints()),
        )?;
        let m = s.first().map_or(0, |x| x.readings.len());
        let r: Vec<f64> = s.iter().flat_map(|x| x.readings.iter().copied()).collect();
        d.set_item("readings", arrays::out_rows(py, r, m))?;
        Ok(d)
    }

    /// The scenario text the run recorded (empty for an import).
    #[getter]
    fn scenario_text(&self) -> &str {
        &self.replay.log.metadata.scenario
    }

    /// The scenario the log was recorded from (the defaults for an import).
    fn scenario(&self) -> Res<PyScenario> {
        let log = &self.replay.log;
        let path = PathBuf::from(format!("{}#scenario", log.file.display()));
        let text = if log.metadata.scenario.trim().is_empty() {
            "name = \"replay\"\n"
        } else {
            &log.metadata.scenario
        };
        Ok(PyScenario {
            loaded: scenario::load_text(&path, text)?,
        })
    }

    /// Whether the log was read to its end (a log cut short is read up to the cut).
    #[getter]
    fn complete(&self) -> bool {
        self.replay.log.complete
    }

    /// What reading and windowing skipped, and why.
    #[getter]
    fn warnings<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyList>> {
        Ok(PyList::new(py, &self.replay.warnings)?)
    }

    fn __repr__(&self) -> String {
        format!(
            "Log({:?}: {} poses of {} readings, robot {:?}, rig {:?})",
            self.replay.log.file.display().to_string(),
            self.replay.poses.len(),
            self.replay.log.model.n_readings(),
            self.replay.log.model.robot().name,
            self.replay.log.model.rig().name
        )
    }
}

/// Reads an MCAP log (a run's `log.mcap`, or `wirecal import`'s) into poses
/// and readings as `wirecal replay` does: stationary windows from the joint
/// motion, each averaged into a pose. `compensation`: a compensation table
/// (a run's `compensation.toml`) applied to the readings, as `replay
/// --compensation` does. A damaged or cut log yields what it holds, with warnings.
#[pyfunction]
#[pyo3(signature = (path, *, compensation=None))]
pub fn read_log(py: Python<'_>, path: PathBuf, compensation: Option<PathBuf>) -> Res<PyLog> {
    let replay = py.detach(|| -> wirecal::Result<Replay> {
        let mut replay = replay_file(&path, &WindowOptions::default())?;
        if let Some(file) = &compensation {
            let table = Compensation::load(file)?;
            let applied = compensation::apply(&replay.log.model, &table, &mut replay.readings)
                .map_err(|e| match (e.kind(), e.file()) {
                    // The table does not fit the log's rig: an error of the table's file.
                    (ErrorKind::Input, None) => Error::at(file, "compensation", e.message()),
                    _ => e,
                })?;
            replay.warnings.extend(applied.warnings());
        } else if let Some(c) = replay::scenario_of(&replay.log, &path)?
            .rig
            .compensation
            .filter(|c| c != "none")
        {
            replay.warnings.push(format!(
                "the run that recorded this log compensated its readings (rig.compensation = \"{c}\"); \
                 these are the raw readings (pass compensation= the run's compensation.toml to read them as the run did)"
            ));
        }
        Ok(replay)
    })?;
    let model = Py::new(
        py,
        PyModel {
            inner: replay.log.model.clone(),
        },
    )?;
    Ok(PyLog { replay, model })
}
