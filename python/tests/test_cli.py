"""The package against the command line: the identification of a run's log
equals the run's report to the last digit, and `wirecal.run` is `wirecal run`.

WIRECAL_RUN_DIR: a `wirecal run` output folder to check against (CI passes
its default run's); WIRECAL_BIN: a folder holding a built `wirecal`, to run
one here. Without either, these tests are skipped."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import wirecal

BIN = os.environ.get("WIRECAL_BIN")
RUN_DIR = os.environ.get("WIRECAL_RUN_DIR")
# A small default run: 30 poses, two splits, no ISO test, few targets.
SMALL = [
    "poses.count=30",
    "identification.splits=[20,30]",
    "outputs.iso9283=false",
    "targets.count=5",
    "outputs.plots=false",
    "outputs.rrd=false",
]


def cli(*args):
    if not BIN:
        pytest.skip("WIRECAL_BIN (a folder holding a built `wirecal`) is not set")
    return subprocess.run([str(Path(BIN) / "wirecal"), *args], check=True, capture_output=True, text=True)


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    if RUN_DIR:
        return Path(RUN_DIR)
    out = tmp_path_factory.mktemp("cli") / "small"
    cli("run", *[a for s in SMALL for a in ("--set", s)], "--out", str(out))
    return out


def test_the_identification_of_the_log_equals_the_cli_report_to_the_last_digit(cli_run):
    report = json.loads((cli_run / "report.json").read_text())
    compensation = cli_run / "compensation.toml"
    log = wirecal.read_log(cli_run / "log.mcap", compensation=compensation if compensation.exists() else None)
    assert len(log.poses) == report["poses"]
    cal = log.scenario().calibration(log.model, len(log.poses))
    assert [s["calibration_poses"] for s in report["splits"]] == cal["splits"]
    compared = 0
    for n, split in zip(cal["splits"], report["splits"]):
        for estimator, run in zip(cal["estimators"], split["runs"]):
            fit = wirecal.identify(
                log.model, log.poses[:n], log.readings[:n], estimator=estimator, **cal["settings"]
            )
            assert run["method"] == estimator
            # Every estimate and σ, bit for bit (JSON's shortest round-trip
            # form read back is the same float), and the solver's summary.
            assert fit.parameters == run["parameters"]
            assert fit.summary.to_dict() == run["summary"]
            assert fit.analysis.to_dict() == split["identifiability"]
            # E_T from the residuals, summed in another order.
            e_t = np.sqrt(np.mean(fit.residuals**2))
            assert e_t == pytest.approx(run["calibration"]["rms"], rel=1e-12)
            compared += 1
    assert compared == len(cal["splits"]) * len(cal["estimators"]) >= 2


def test_run_is_wirecal_run(tmp_path):
    """The same scenario through `wirecal run` and `wirecal.run`: the same report and the same log, byte for byte."""
    cli("run", *[a for s in SMALL for a in ("--set", s)], "--out", str(tmp_path / "cli"))
    report = wirecal.run(set=SMALL, out=tmp_path / "py")
    assert report == json.loads((tmp_path / "cli" / "report.json").read_text())
    for f in ["report.json", "report.md", "log.mcap", "parameters.csv", "calibrated-robot.urdf", "expectations.txt"]:
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f


def test_a_missed_expectation_raises_with_the_outputs_in_place(tmp_path):
    out = tmp_path / "missed"
    with pytest.raises(wirecal.errors.CheckError) as e:
        wirecal.run(set=SMALL + ["expect=[{index=\"E_T\", stage=\"before\", split=20, min=0.0, max=1e-6}]"], out=out, check=True)
    assert e.value.exit_code == 1
    assert "MISSED" in (out / "expectations.txt").read_text()
    assert e.value.report == json.loads((out / "report.json").read_text())


def test_a_log_read_back_holds_the_run_s_poses(tmp_path):
    report = wirecal.run(set=SMALL, out=tmp_path / "run")
    log = wirecal.read_log(tmp_path / "run" / "log.mcap")
    assert log.complete and log.poses.shape == (report["poses"], 6)
    assert log.readings.shape == (report["poses"], 6)
    assert log.truth is not None and log.truth.shape == (log.model.n_params,)
    samples = log.samples
    assert samples["q"].shape == (len(samples["t_s"]), 6) == (samples["readings"].shape[0], 6)
    assert np.all(np.diff(samples["t_s"]) >= 0)
    assert len(log.windows) == report["poses"]
    # Without the run's compensation table, replay warns that the run compensated.
    assert any("compensated its readings" in w for w in log.warnings)
    again = wirecal.read_log(tmp_path / "run" / "log.mcap", compensation=tmp_path / "run" / "compensation.toml")
    assert not any("compensated its readings" in w for w in again.warnings)
    assert not np.array_equal(again.readings, log.readings) and np.array_equal(again.poses, log.poses)
