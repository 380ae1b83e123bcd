//! Robots, rigs and the model: loading assets, the parameter vector, and the
//! kinematics (readings, their Jacobians, the gripper frame) at given joint
//! angles and parameters.

use crate::arrays::{self, Floats};
use crate::errors::{Res, argument};
use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use wirecal::kinematics;
use wirecal::model::Robot;
use wirecal::model::poses;
use wirecal::model::urdf::UrdfOptions;
use wirecal::model::{Layout, Rig};
use wirecal::model::{Model, poses::MAX_POSES};
use wirecal::truth::{self, Perturbation};

/// A path or built-in name as wirecal's loaders take it.
fn name_or_path(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// A nominal serial robot of 1 to 12 joints (revolute or prismatic), from a built-in name (`doghi`) or a TOML or URDF file.
#[pyclass(name = "Robot", module = "wirecal", frozen)]
#[derive(Clone)]
pub struct PyRobot {
    pub inner: Robot,
}

#[pymethods]
impl PyRobot {
    /// Loads a robot: a built-in name (`doghi`) or a TOML or URDF file. For a
    /// URDF, `tip` is the gripper's link (default: the file's last link) and
    /// `package_path` the folders where `package://NAME/…` meshes are found.
    #[staticmethod]
    #[pyo3(signature = (name_or_path, *, tip=None, package_path=Vec::new()))]
    fn load(
        py: Python<'_>,
        name_or_path: PathBuf,
        tip: Option<String>,
        package_path: Vec<PathBuf>,
    ) -> Res<PyRobot> {
        let options = UrdfOptions { tip, package_path };
        let name = self::name_or_path(&name_or_path);
        let inner = py.detach(|| Robot::load_with(&name, &options))?;
        Ok(PyRobot { inner })
    }

    /// The asset's name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// The asset's description (where its numbers come from).
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }

    /// The joints' names, base to wrist.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// The joint ranges, shape (N, 2): min and max, rad.
    #[getter]
    fn ranges<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let r = self.inner.ranges();
        arrays::out_rows(py, r.iter().flat_map(|&(a, b)| [a, b]).collect(), 2)
    }

    /// What loading worked around (a URDF mesh not found, …).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    fn __repr__(&self) -> String {
        format!("Robot({:?})", self.inner.name)
    }
}

/// A nominal rig: draw-wire sensors (ground and gripper points) or a laser
/// tracker, from a built-in name (`isotropic`, `portal`, `tracker`, …) or a TOML file.
#[pyclass(name = "Rig", module = "wirecal", frozen)]
#[derive(Clone)]
pub struct PyRig {
    pub inner: Rig,
}

#[pymethods]
impl PyRig {
    /// Loads a rig: a built-in name (`isotropic`, `portal`, `tracker`,
    /// `isotropic-shared`, `ur5e-isotropic`) or a TOML file.
    #[staticmethod]
    fn load(py: Python<'_>, name_or_path: PathBuf) -> Res<PyRig> {
        let name = self::name_or_path(&name_or_path);
        Ok(PyRig {
            inner: py.detach(|| Rig::load(&name))?,
        })
    }

    /// The same rig with its first `n` sensors only.
    fn with_sensors(&self, n: usize) -> Res<PyRig> {
        Ok(PyRig {
            inner: self.inner.with_sensors(n)?,
        })
    }

    /// The asset's name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// The asset's description.
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }

    /// `"portal"`, `"isotropic"` or `"tracker"`.
    #[getter]
    fn layout(&self) -> &'static str {
        match self.inner.layout {
            Layout::Portal => "portal",
            Layout::Isotropic => "isotropic",
            Layout::Tracker => "tracker",
        }
    }

    /// Whether the rig is a laser tracker's (readings are reflector points).
    #[getter]
    fn is_tracker(&self) -> bool {
        self.inner.tracker.is_some()
    }

    /// The sensors' names (none on a tracker rig).
    #[getter]
    fn sensor_names(&self) -> Vec<String> {
        self.inner.sensors.iter().map(|s| s.name.clone()).collect()
    }

    /// Each sensor, a dict: `name`, the `ground` and `gripper` point it
    /// joins (names), its `range` (m), `zero_offset` (m) and `eyelet`
    /// (its wire end's offset from the gripper point, gripper frame, m).
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let rig = &self.inner;
        rig.sensors
            .iter()
            .map(|s| {
                let d = PyDict::new(py);
                d.set_item("name", &s.name)?;
                d.set_item("ground", &rig.ground[s.ground].name)?;
                d.set_item("gripper", &rig.gripper[s.gripper].name)?;
                d.set_item("range", [s.range.0, s.range.1])?;
                d.set_item("zero_offset", s.zero_offset)?;
                d.set_item("eyelet", [s.eyelet.x, s.eyelet.y, s.eyelet.z])?;
                Ok(d)
            })
            .collect()
    }

    /// The ground points' (nozzles') names.
    #[getter]
    fn ground_names(&self) -> Vec<String> {
        self.inner.ground.iter().map(|p| p.name.clone()).collect()
    }

    /// The gripper points' (or reflectors') names.
    #[getter]
    fn gripper_names(&self) -> Vec<String> {
        self.inner.gripper.iter().map(|p| p.name.clone()).collect()
    }

    /// The home (zeroing) pose, shape (N,), rad.
    #[getter]
    fn home<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::out_slice(py, &self.inner.home)
    }

    /// The joint ranges poses are drawn in, shape (N, 2), rad.
    #[getter]
    fn workspace<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let w = &self.inner.workspace;
        arrays::out_rows(py, w.iter().flat_map(|&(a, b)| [a, b]).collect(), 2)
    }

    fn __repr__(&self) -> String {
        format!("Rig({:?})", self.inner.name)
    }
}

/// The robot given as a `Robot` or a name or path.
#[derive(FromPyObject)]
pub enum RobotArg<'py> {
    Robot(Bound<'py, PyRobot>),
    Name(PathBuf),
}

/// The rig given as a `Rig` or a name or path.
#[derive(FromPyObject)]
pub enum RigArg<'py> {
    Rig(Bound<'py, PyRig>),
    Name(PathBuf),
}

/// A nominal robot on a nominal rig: the calibration model, its named
/// parameter vector (SI units: m, rad) and its kinematics.
#[pyclass(name = "Model", module = "wirecal", frozen)]
#[derive(Clone)]
pub struct PyModel {
    pub inner: Model,
}

/// Readings of `model` at joint angles `q` with parameters `x` (default nominal).
fn at_poses<'py, T>(
    model: &Model,
    q: &Floats<'py>,
    x: Option<&Floats<'py>>,
    f: impl Fn(&Model, &nalgebra::DVector<f64>, &poses::Pose) -> T,
) -> Res<(Vec<T>, bool)> {
    let p = arrays::poses("q", q, model)?;
    let x = arrays::params("x", x, model)?;
    Ok((p.poses.iter().map(|q| f(model, &x, q)).collect(), p.single))
}

#[pymethods]
impl PyModel {
    /// The model of `robot` on `rig` (each an object or a built-in name or
    /// path). `sensor_gain` adds a scale error per sensor (`gain1 …`),
    /// `joint_compliance` a compliance per joint (`c1 … c6`);
    /// `shared_points` drops the rig's eyelets (every wire ends at its
    /// gripper point, as the paper's identifier assumes).
    #[new]
    #[pyo3(signature = (robot, rig, *, sensor_gain=false, joint_compliance=false, shared_points=false))]
    fn new(
        py: Python<'_>,
        robot: RobotArg<'_>,
        rig: RigArg<'_>,
        sensor_gain: bool,
        joint_compliance: bool,
        shared_points: bool,
    ) -> Res<PyModel> {
        let robot = match robot {
            RobotArg::Robot(r) => r.get().inner.clone(),
            RobotArg::Name(n) => PyRobot::load(py, n, None, Vec::new())?.inner,
        };
        let rig = match rig {
            RigArg::Rig(r) => r.get().inner.clone(),
            RigArg::Name(n) => PyRig::load(py, n)?.inner,
        };
        let mut m = Model::try_new(robot, rig)?;
        if shared_points {
            m = m.with_shared_points();
        }
        if sensor_gain {
            m = m.with_sensor_gain();
        }
        if joint_compliance {
            m = m.with_joint_compliance();
        }
        Ok(PyModel { inner: m })
    }

    /// The robot.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot {
            inner: self.inner.robot().clone(),
        }
    }

    /// The rig.
    #[getter]
    fn rig(&self) -> PyRig {
        PyRig {
            inner: self.inner.rig().clone(),
        }
    }

    /// The parameter names, in vector order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.names().to_vec()
    }

    /// Each parameter's unit (`m`, `rad`, `1` for a gain, `rad/(N·m)`), in vector order.
    #[getter]
    fn units(&self) -> Vec<&'static str> {
        (0..self.inner.n_params())
            .map(|i| self.inner.layout().kind(i).unit())
            .collect()
    }

    /// The number of parameters.
    #[getter]
    fn n_params(&self) -> usize {
        self.inner.n_params()
    }

    /// Readings per pose: one per wire sensor, or x y z per tracker reflector.
    #[getter]
    fn n_readings(&self) -> usize {
        self.inner.n_readings()
    }

    /// The σ of one reading the EKFs assume unless told, m.
    #[getter]
    fn reading_sigma(&self) -> f64 {
        self.inner.reading_sigma()
    }

    /// The index of parameter `name` in the vector.
    fn index(&self, name: &str) -> Res<usize> {
        self.inner.index_of(name).ok_or_else(|| {
            argument(
                "name",
                format!(
                    "no parameter `{name}` in this model: expected one of model.names ({} …)",
                    self.inner.names()[..4].join(", ")
                ),
            )
        })
    }

    /// The nominal parameter vector, shape (n_params,): zero robot errors,
    /// the nominal points and the sensors' zero offsets.
    fn nominal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::out_vector(py, &self.inner.nominal_params())
    }

    /// `n` joint vectors drawn uniformly in the rig's workspace, shape (n, N), rad.
    #[pyo3(signature = (n, seed=1))]
    fn uniform_poses<'py>(
        &self,
        py: Python<'py>,
        n: usize,
        seed: u64,
    ) -> Res<Bound<'py, PyArray2<f64>>> {
        if n > MAX_POSES {
            return Err(argument(
                "n",
                format!("expected at most {MAX_POSES} poses, found {n}"),
            ));
        }
        Ok(arrays::out_poses(
            py,
            &poses::uniform(&self.inner.rig().workspace, n, seed),
            self.inner.n_joints(),
        ))
    }

    /// The readings at joint angles `q` (shape (N,) or (n, N), rad) with
    /// parameters `x` (default nominal), m: shape (n_readings,) or (n, n_readings).
    #[pyo3(signature = (q, x=None))]
    fn readings<'py>(
        &self,
        py: Python<'py>,
        q: Floats<'py>,
        x: Option<Floats<'py>>,
    ) -> Res<Bound<'py, PyAny>> {
        let (r, single) = at_poses(&self.inner, &q, x.as_ref(), |m, x, q| {
            kinematics::readings(m, x, q)
        })?;
        Ok(arrays::out_per_pose(py, r, single))
    }

    /// The readings' Jacobian with respect to every parameter at joint
    /// angles `q` with parameters `x`: shape (n_readings, n_params), or
    /// (n, n_readings, n_params) for n poses (analytic).
    #[pyo3(signature = (q, x=None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: Floats<'py>,
        x: Option<Floats<'py>>,
    ) -> Res<Bound<'py, PyAny>> {
        let (j, single) = at_poses(&self.inner, &q, x.as_ref(), |m, x, q| {
            kinematics::reading_jacobian(m, x, q).1
        })?;
        Ok(arrays::out_matrices(py, &j, single))
    }

    /// The readings' Jacobian with respect to the joint angles: shape
    /// (n_readings, N), or (n, n_readings, N).
    #[pyo3(signature = (q, x=None))]
    fn joint_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: Floats<'py>,
        x: Option<Floats<'py>>,
    ) -> Res<Bound<'py, PyAny>> {
        let (j, single) = at_poses(&self.inner, &q, x.as_ref(), |m, x, q| {
            kinematics::reading_joint_jacobian(m, x, q)
        })?;
        Ok(arrays::out_matrices(py, &j, single))
    }

    /// The gripper frame in the world (robot base) frame as a 4 × 4
    /// homogeneous transform, m: shape (4, 4), or (n, 4, 4).
    #[pyo3(signature = (q, x=None))]
    fn tool<'py>(
        &self,
        py: Python<'py>,
        q: Floats<'py>,
        x: Option<Floats<'py>>,
    ) -> Res<Bound<'py, PyAny>> {
        let (t, single) = at_poses(&self.inner, &q, x.as_ref(), |m, x, q| {
            let f = kinematics::tool_frame(m, x, q);
            DMatrix::from_fn(4, 4, |i, j| match (i, j) {
                (3, 3) => 1.0,
                (3, _) => 0.0,
                (_, 3) => f.p[i],
                _ => f.r[(i, j)],
            })
        })?;
        Ok(arrays::out_matrices(py, &t, single))
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(robot={:?}, rig={:?}, {} parameters, {} readings a pose)",
            self.inner.robot().name,
            self.inner.rig().name,
            self.inner.n_params(),
            self.inner.n_readings()
        )
    }
}

/// A true parameter vector drawn about nominal with the bench's default
/// perturbation (σ 1 mm and 2 mrad on the robot, 3 mm on the points, 2 mm
/// on the zero offsets) times `scale`; the same seed gives the same truth.
#[pyfunction]
#[pyo3(signature = (model, seed, *, scale=1.0))]
pub fn draw_truth<'py>(
    py: Python<'py>,
    model: &PyModel,
    seed: u64,
    scale: f64,
) -> Res<Bound<'py, PyArray1<f64>>> {
    if !(scale.is_finite() && scale >= 0.0) {
        return Err(argument(
            "scale",
            format!("expected a finite factor ≥ 0, found {scale}"),
        ));
    }
    let d = Perturbation::DEFAULT;
    let spec = Perturbation {
        translation: d.translation * scale,
        rotation: d.rotation * scale,
        ground: d.ground * scale,
        gripper: d.gripper * scale,
        dl: d.dl * scale,
    };
    Ok(arrays::out_vector(
        py,
        &truth::draw(&model.inner, &spec, seed),
    ))
}
