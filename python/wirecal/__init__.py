"""wirecal: kinematic calibration of 6R robot arms with draw-wire sensors
(or a laser tracker), from Python.

The same crate as the ``wirecal`` command line, bound with PyO3: load a
robot and a rig, compute readings and Jacobians, ask what a pose set can
identify, identify (Newton-Raphson or the EKF) from joint angles and
readings, predict the accuracy a calibration will reach, run a scenario on
the simulated bench and read its log. Arrays are numpy float64 arrays in SI
units (m, rad); errors are :mod:`wirecal.errors` exceptions carrying
wirecal's message.

    >>> import wirecal
    >>> model = wirecal.Model("doghi", "isotropic")
    >>> poses = model.uniform_poses(50, seed=1)
    >>> truth = wirecal.draw_truth(model, seed=1)
    >>> readings = model.readings(poses, truth)
    >>> fit = wirecal.identify(model, poses, readings)
    >>> fit.summary.converged
    True
"""

from ._wirecal import (
    Analysis,
    Identification,
    Log,
    Model,
    Prediction,
    Rig,
    Robot,
    Scenario,
    Summary,
    __version__,
    draw_truth,
    identifiability,
    identify,
    load_scenario,
    predict,
    read_log,
    run,
)
from . import errors
from .errors import WirecalError

__all__ = [
    "Analysis",
    "Identification",
    "Log",
    "Model",
    "Prediction",
    "Rig",
    "Robot",
    "Scenario",
    "Summary",
    "WirecalError",
    "__version__",
    "draw_truth",
    "errors",
    "identifiability",
    "identify",
    "load_scenario",
    "predict",
    "read_log",
    "run",
]
