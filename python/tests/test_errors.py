"""Errors are exceptions of wirecal.errors carrying wirecal's message."""

import numpy as np
import pytest

import wirecal
from wirecal import errors


def test_an_array_of_the_wrong_shape_names_the_argument(model, poses, readings):
    with pytest.raises(errors.InputError) as e:
        wirecal.identify(model, poses, readings[:, :4])
    assert e.value.place == "readings"
    assert str(e.value).startswith("readings: expected 40 × 6 readings")
    assert (e.value.kind, e.value.exit_code) == ("Input", 2)
    assert isinstance(e.value, ValueError) and isinstance(e.value, wirecal.WirecalError)
    with pytest.raises(errors.InputError, match=r"^poses: expected joint angles of shape \(6,\) or \(n, 6\)"):
        wirecal.identify(model, poses[:, :5], readings)


def test_an_infinite_reading_is_refused_with_its_place(model, poses, readings):
    bad = readings.copy()
    bad[3, 2] = np.inf
    with pytest.raises(errors.InputError, match=r"reading 3 of pose 3 is inf: expected a finite length \(or NaN: not taken\)"):
        wirecal.identify(model, poses, bad)


def test_nan_is_a_reading_not_taken_but_a_pose_needs_one(model, poses, readings):
    some = readings.copy()
    some[3, 2] = np.nan
    assert wirecal.identify(model, poses, some).summary.converged
    some[5, :] = np.nan
    with pytest.raises(errors.InputError, match=r"pose 5 has no reading taken \(all NaN\): expected at least one"):
        wirecal.identify(model, poses, some)


def test_no_pose_cannot_identify(model):
    with pytest.raises(errors.UnidentifiableError) as e:
        wirecal.identify(model, np.zeros((0, 6)), np.zeros((0, 6)))
    assert e.value.exit_code == 4
    assert str(e.value) == "identifiability needs at least one pose"


def test_a_missing_asset_is_a_file_error_naming_the_file(tmp_path):
    missing = tmp_path / "arm.urdf"
    with pytest.raises(errors.FileError) as e:
        wirecal.Robot.load(missing)
    assert e.value.file == str(missing) and e.value.exit_code == 5
    assert isinstance(e.value, OSError)
    assert str(e.value).startswith(str(missing))


def test_a_bad_asset_names_the_file_and_the_key(tmp_path):
    rig = tmp_path / "rig.toml"
    rig.write_text('name = "r"\nbogus = 1\n')
    with pytest.raises(errors.InputError) as e:
        wirecal.Rig.load(rig)
    assert e.value.file == str(rig)
    assert str(rig) in str(e.value)


def test_bad_settings_are_named(model, poses, readings):
    with pytest.raises(errors.InputError, match=r"^estimator: algorithm `lm`: expected nr"):
        wirecal.identify(model, poses, readings, estimator="lm")
    with pytest.raises(errors.InputError, match=r"^priority: priority entry `wrist`"):
        wirecal.identify(model, poses, readings, priority="robot,wrist")
    with pytest.raises(errors.InputError, match=r"^rtol: expected a relative tolerance in \(0, 1\)"):
        wirecal.identifiability(model, poses, rtol=2.0)
    with pytest.raises(errors.InputError, match=r"^prior_sigma: expected 63 prior"):
        wirecal.identify(model, poses, readings, estimator="ekf", prior_sigma=[1.0])
    with pytest.raises(errors.InputError, match=r"^name: no parameter `a9`"):
        model.index("a9")


def test_a_file_that_is_not_a_log_is_a_log_error(tmp_path):
    f = tmp_path / "log.mcap"
    f.write_bytes(b"not an mcap file at all")
    with pytest.raises(wirecal.WirecalError) as e:
        wirecal.read_log(f)
    assert e.value.kind in ("Log", "Input") and e.value.file == str(f)
    with pytest.raises(errors.FileError):
        wirecal.read_log(tmp_path / "absent.mcap")


def test_a_bad_override_names_it(tmp_path):
    with pytest.raises(errors.InputError) as e:
        wirecal.run(set=["poses.count=many"], out=tmp_path / "out")
    assert "override `poses.count=many`" in str(e.value)
    assert not (tmp_path / "out").exists()
    with pytest.raises(errors.InputError, match=r"^set: expected overrides"):
        wirecal.run(set=3, out=tmp_path / "out")
