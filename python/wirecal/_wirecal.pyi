"""Type stubs of wirecal's native module (src/*.rs); ``help()`` on each
object gives its full docstring. Arrays are float64 numpy arrays in SI
units (m, rad; a prismatic joint's value in m); array-like arguments (lists,
integer arrays) are converted. N is the model's joint count: joint vectors are
(N,) or (n, N), refused with both counts otherwise."""

from __future__ import annotations

import os
import pathlib
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Array = npt.NDArray[np.float64]
PathLike = Union[str, os.PathLike[str]]

class Robot:
    """A nominal serial robot of 1 to 12 joints (revolute or prismatic), from a built-in name (``doghi``) or a TOML or URDF file."""

    @staticmethod
    def load(
        name_or_path: PathLike,
        *,
        tip: Optional[str] = None,
        package_path: Sequence[PathLike] = (),
    ) -> Robot: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def ranges(self) -> Array:
        """Joint ranges, shape (N, 2): min and max, rad."""
    @property
    def warnings(self) -> list[str]: ...

class Rig:
    """A nominal rig: draw-wire sensors or a laser tracker, from a built-in
    name (``isotropic``, ``portal``, ``tracker``, ...) or a TOML file."""

    @staticmethod
    def load(name_or_path: PathLike) -> Rig: ...
    def with_sensors(self, n: int) -> Rig:
        """The same rig with its first ``n`` sensors only."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def layout(self) -> str:
        """``"portal"``, ``"isotropic"`` or ``"tracker"``."""
    @property
    def is_tracker(self) -> bool: ...
    @property
    def sensor_names(self) -> list[str]: ...
    @property
    def ground_names(self) -> list[str]: ...
    @property
    def gripper_names(self) -> list[str]: ...
    @property
    def home(self) -> Array:
        """The zeroing pose, shape (N,), rad."""
    @property
    def workspace(self) -> Array:
        """Joint ranges poses are drawn in, shape (N, 2), rad."""

class Model:
    """A nominal robot on a nominal rig: the named parameter vector and its kinematics."""

    def __init__(
        self,
        robot: Union[Robot, PathLike],
        rig: Union[Rig, PathLike],
        *,
        sensor_gain: bool = False,
        joint_compliance: bool = False,
        shared_points: bool = False,
    ) -> None: ...
    @property
    def robot(self) -> Robot: ...
    @property
    def rig(self) -> Rig: ...
    @property
    def names(self) -> list[str]:
        """Parameter names, in vector order."""
    @property
    def units(self) -> list[str]: ...
    @property
    def n_params(self) -> int: ...
    @property
    def n_readings(self) -> int:
        """Readings per pose: one per wire sensor, x y z per tracker reflector."""
    @property
    def reading_sigma(self) -> float: ...
    def index(self, name: str) -> int: ...
    def nominal(self) -> Array:
        """The nominal parameter vector, shape (n_params,)."""
    def uniform_poses(self, n: int, seed: int = 1) -> Array:
        """``n`` joint vectors drawn uniformly in the rig's workspace, shape (n, N)."""
    def readings(self, q: ArrayLike, x: Optional[ArrayLike] = None) -> Array:
        """Readings at ``q`` ((N,) or (n, N)) with parameters ``x`` (default
        nominal): (n_readings,) or (n, n_readings), m."""
    def jacobian(self, q: ArrayLike, x: Optional[ArrayLike] = None) -> Array:
        """d readings / d parameters: (n_readings, n_params) or (n, n_readings, n_params)."""
    def joint_jacobian(self, q: ArrayLike, x: Optional[ArrayLike] = None) -> Array:
        """d readings / d joint angles: (n_readings, N) or (n, n_readings, N)."""
    def tool(self, q: ArrayLike, x: Optional[ArrayLike] = None) -> Array:
        """The gripper frame as a 4 × 4 homogeneous transform: (4, 4) or (n, 4, 4)."""

class Analysis:
    """What a pose set can identify: rank, named null space, subset, observability."""

    @property
    def poses(self) -> int: ...
    @property
    def readings(self) -> int: ...
    @property
    def names(self) -> list[str]: ...
    @property
    def rank(self) -> int: ...
    @property
    def rtol(self) -> float: ...
    @property
    def gap(self) -> float: ...
    @property
    def singular_values(self) -> Array: ...
    @property
    def null_space(self) -> list[dict[str, Any]]:
        """One dict per missing rank: ``gauge``, ``terms`` ([name, coefficient]), ``text``."""
    @property
    def selected(self) -> list[str]: ...
    @property
    def selected_indices(self) -> list[int]: ...
    @property
    def fixed(self) -> list[str]: ...
    @property
    def fixed_indices(self) -> list[int]: ...
    @property
    def observability(self) -> dict[str, float]: ...
    def to_dict(self) -> dict[str, Any]: ...

class Summary:
    """How the solver went: iterations, costs, why it stopped."""

    @property
    def algorithm(self) -> str: ...
    @property
    def initial_cost(self) -> float: ...
    @property
    def initial_rms(self) -> float: ...
    @property
    def final_rms(self) -> float: ...
    @property
    def iterations(self) -> list[dict[str, Any]]: ...
    @property
    def termination(self) -> str: ...
    @property
    def converged(self) -> bool: ...
    @property
    def readings(self) -> int: ...
    @property
    def parameters(self) -> int: ...
    def report(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...

class Identification:
    """An identification: estimate, σ, covariance, summary, analysis, residuals."""

    @property
    def model(self) -> Model: ...
    @property
    def params(self) -> Array:
        """The full parameter vector (estimated subset, the rest at nominal)."""
    @property
    def subset(self) -> list[str]: ...
    @property
    def subset_indices(self) -> list[int]: ...
    @property
    def sigma(self) -> Array:
        """σ of each estimated parameter, subset order."""
    @property
    def covariance(self) -> Array: ...
    @property
    def correlation(self) -> Array: ...
    @property
    def noise_sigma(self) -> float: ...
    @property
    def summary(self) -> Summary: ...
    @property
    def analysis(self) -> Analysis: ...
    @property
    def parameters(self) -> list[dict[str, Any]]:
        """Every parameter's row as report.json writes it: ``name``,
        ``nominal``, ``estimate``, ``sigma``, ``prior``, ``predicted_sigma``,
        ``status`` (identified, held_gauge, held_weak), ``held_by``."""
    @property
    def residuals(self) -> Array:
        """measured − model at the estimate, (n, n_readings), m."""
    @property
    def residuals_before(self) -> Array:
        """measured − model at nominal, (n, n_readings), m."""
    def predict(self, q: ArrayLike) -> Array:
        """The readings the identified model predicts at ``q``."""

class Prediction:
    """Predicted accuracy after calibration, from the nominal model alone."""

    @property
    def subset(self) -> list[str]:
        """The estimated subset, as ``identify`` chooses it (weak parameters held)."""
    @property
    def held(self) -> list[str]:
        """The parameters held as weak: nominal in the estimate."""
    @property
    def covariance(self) -> Array:
        """Of the errors of ``subset`` then ``held`` (SI)."""
    @property
    def calibration(self) -> dict[str, float]: ...
    @property
    def control(self) -> Optional[dict[str, float]]: ...
    def at(self, q: ArrayLike) -> dict[str, float]: ...
    def over(self, poses: ArrayLike) -> dict[str, float]: ...

class Scenario:
    """A scenario file, loaded and overridden."""

    @property
    def name(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def text(self) -> str: ...
    @property
    def path(self) -> pathlib.Path: ...
    def model(self) -> Model: ...
    def calibration(self, model: Model, measured: int) -> dict[str, Any]:
        """``splits``, ``estimators`` and ``settings`` (``identify``'s keyword arguments) of a run."""

class Log:
    """A log read back into poses and readings."""

    @property
    def file(self) -> pathlib.Path: ...
    @property
    def model(self) -> Model: ...
    @property
    def poses(self) -> Array:
        """(n, N), rad."""
    @property
    def readings(self) -> Array:
        """(n, n_readings), m."""
    @property
    def truth(self) -> Optional[Array]: ...
    @property
    def windows(self) -> list[dict[str, Any]]: ...
    @property
    def samples(self) -> dict[str, Array]:
        """``t_s`` (k,), ``q`` (k, 6), ``readings`` (k, n_sensors)."""
    @property
    def scenario_text(self) -> str: ...
    def scenario(self) -> Scenario: ...
    @property
    def complete(self) -> bool: ...
    @property
    def warnings(self) -> list[str]: ...

def draw_truth(model: Model, seed: int, *, scale: float = 1.0) -> Array:
    """A true parameter vector drawn about nominal with the bench's default perturbation."""

def identifiability(
    model: Model,
    poses: ArrayLike,
    *,
    priority: Optional[str] = None,
    rtol: Optional[float] = None,
) -> Analysis: ...
def identify(
    model: Model,
    poses: ArrayLike,
    readings: ArrayLike,
    *,
    estimator: str = "nr",
    priority: Optional[str] = None,
    rtol: Optional[float] = None,
    noise_sigma: Optional[float] = None,
    prior_sigma: Optional[ArrayLike] = None,
    max_iterations: Optional[int] = None,
) -> Identification:
    """Identifies from joint angles (n, N) and readings (n, n_readings):
    ``estimator`` ``nr`` (Newton-Raphson), ``ekf`` (iterated EKF) or ``ekf1``.
    A NaN reading is one not taken (it weighs nothing); every pose needs one."""

def predict(
    model: Model,
    calibration: ArrayLike,
    control: Optional[ArrayLike] = None,
    *,
    reading_sigma: Optional[float] = None,
    resolution: Optional[float] = None,
    compensation_residual: float = 0.0,
    joint_sigma: Optional[ArrayLike] = None,
    lost_motion: Optional[ArrayLike] = None,
    priority: Optional[str] = None,
    rtol: Optional[float] = None,
) -> Prediction:
    """The predicted accuracy of calibrating on ``calibration`` (n, N). The
    budget defaults to the rig's sensors and the bench's default physics for
    the robot; ``joint_sigma`` and ``lost_motion`` are one figure or N (one per
    joint), rad, m for a prismatic joint."""

def run(
    scenario: Optional[PathLike] = None,
    *,
    set: Union[Mapping[str, Any], Sequence[str], None] = None,
    seed: Optional[int] = None,
    out: Optional[PathLike] = None,
    check: bool = False,
    quick: bool = False,
    rrd: Optional[PathLike] = None,
    verbose: bool = False,
) -> dict[str, Any]:
    """Runs a scenario as ``wirecal run`` does; returns its report.json as a dict."""

def load_scenario(
    path: Optional[PathLike] = None,
    *,
    set: Union[Mapping[str, Any], Sequence[str], None] = None,
    seed: Optional[int] = None,
) -> Scenario: ...
def read_log(path: PathLike, *, compensation: Optional[PathLike] = None) -> Log:
    """Reads an MCAP log into poses and readings as ``wirecal replay`` does."""
