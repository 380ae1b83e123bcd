"""The same laser-tracker data identified by wirecal and by FIGAROH 1.0.2,
fits and times side by side.

The data: the DOGHI stand-in measured by the laser tracker rig
(assets/rigs/tracker.toml, three reflectors) on wirecal's simulated bench,
the first 60 measured poses (the robot's own scatter, compliance and lost
motion in them). wirecal identifies them through its front door
(Newton-Raphson on the identifiable subset, 33 parameters); FIGAROH
(Pinocchio, SciPy's Levenberg-Marquardt) from the same points and joint
angles in its CSV layout, twice: with its own parameter selection, and with
its parameter set matched to wirecal's (every joint's six placement errors,
the base and the markers, reduced by FIGAROH's own elimination on the data
to the identifiable ones). wirecal weights a tracker's points along and
across the beam; FIGAROH weighs every coordinate alike, so wirecal also
fits them unweighted (the rig with one σ at every range and direction),
FIGAROH's own cost, which its matched fit is compared with, and with a
prior that holds no weak parameter (FIGAROH estimates them all). The poses are
those on which all three reflectors were seen (FIGAROH's layout has no
missing marker). FIGAROH runs in its own virtual environment, this
same file in worker mode:

    python3 -m venv figaroh-venv && figaroh-venv/bin/pip install figaroh==1.0.2
    pip install ./python
    python python/examples/figaroh_comparison.py --figaroh-python figaroh-venv/bin/python \\
        [--wirecal-bin target/release] [--poses 60] [--repeat 3]

Pinocchio refuses a URDF whose joint and link share a name: the worker
reads a copy of assets/robots/doghi.urdf whose fixed joint `gripper` is
renamed `gripper_joint` (the link, the tool frame, keeps its name).
Times are medians on this machine: wirecal's identify in this process (of
20 runs or more), and with --wirecal-bin the points imported into a log
(`wirecal import`), read and identified here and replayed by `wirecal
replay`, a whole process that reads the log, identifies and writes its
reports; FIGAROH's initialize() + solve() and its least_squares call alone
(of `--repeat` runs).
"""

import argparse
import contextlib
import io
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve()
REPO = HERE.parents[2]
JOINTS = [f"q{j}" for j in range(1, 7)]


def median_time(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


# ---------------------------------------------------------------- FIGAROH side


def figaroh_worker(work: Path, repeat: int) -> None:
    """Runs in FIGAROH's environment: fits work/data.csv, writes work/figaroh.json."""
    import numpy as np
    import pinocchio as pin
    from figaroh.calibration.base_calibration import BaseCalibration
    from figaroh.calibration.calibration_tools import calc_updated_fkm, initialize_variables
    from scipy.optimize import least_squares

    class TrackerCalibration(BaseCalibration):
        """Position-only markers seen from an unknown tracker frame."""

        def __init__(self, robot, config):
            super().__init__(robot, config)
            self.calib_config["known_baseframe"] = False
            self.calib_config["known_tipframe"] = False

        def cost_function(self, var):
            # Unweighted point residuals, m: what wirecal's N-R minimises.
            fk = calc_updated_fkm(self.model, self.data, var, self.q_measured, self.calib_config)
            return fk - self.PEE_measured

    base = ["base_px", "base_py", "base_pz", "base_phix", "base_phiy", "base_phiz"]
    axes = ["px", "py", "pz", "phix", "phiy", "phiz"]
    markers = [f"pEE{c}_{k}" for k in (1, 2, 3) for c in "xyz"]

    def calibrate(matched: bool):
        robot = pin.RobotWrapper.BuildFromURDF(str(work / "doghi.urdf"))
        c = TrackerCalibration(robot, str(work / "config.yaml"))
        c.initialize()
        if matched:
            # The complete set (joint 1's placement is the base frame's),
            # reduced to what the data identify by FIGAROH's own elimination.
            c.calib_config["param_name"] = base + [f"d_{a}_{j}" for j in JOINTS[1:] for a in axes] + markers
            c.eliminate_absorbed_parameters()
        with contextlib.redirect_stdout(io.StringIO()):
            result = c.solve(max_iterations=1, enable_logging=False)
        return c, result

    out = {}
    for label, matched in [("own", False), ("matched", True)]:
        t, (c, result) = median_time(lambda: calibrate(matched), repeat)
        r = c.cost_function(result.x)
        var0, _ = initialize_variables(c.calib_config, mode=0)
        guess = c.initial_frame_guess()
        for i, name in enumerate(c.calib_config["param_name"]):
            var0[i] = guess.get(name, var0[i])
        t_lm, lm = median_time(lambda: least_squares(c._objective, var0, method="lm", max_nfev=1000), repeat)
        out[label] = {
            "parameters": len(result.x),
            "names": list(c.calib_config["param_name"]),
            "rms": float(np.sqrt(np.mean(r**2))),
            "max": float(np.max(np.abs(r))),
            "success": bool(result.success),
            "seconds": t,
            "lm_seconds": t_lm,
            "lm_nfev": int(lm.nfev),
            "lm_rms": float(np.sqrt(np.mean(c.cost_function(lm.x) ** 2))),
        }
    import figaroh

    out["version"] = getattr(figaroh, "__version__", "?")
    (work / "figaroh.json").write_text(json.dumps(out, indent=1))


# ---------------------------------------------------------------- wirecal side


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--figaroh-python", type=Path, help="python of a virtual environment with figaroh==1.0.2")
    ap.add_argument("--wirecal-bin", type=Path, help="folder holding a built `wirecal`, to time `wirecal replay` too")
    ap.add_argument("--poses", type=int, default=60, help="measured poses to identify from (default 60)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per time, the median is shown (default 3)")
    ap.add_argument("--work", type=Path, help="folder for the data and FIGAROH's inputs (default: a temporary one)")
    ap.add_argument("--figaroh-worker", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.figaroh_worker:
        return figaroh_worker(args.figaroh_worker, args.repeat)

    import numpy as np

    import wirecal

    work = args.work or Path(tempfile.mkdtemp(prefix="wirecal-figaroh-"))
    work.mkdir(parents=True, exist_ok=True)
    # The data: the default scenario's robot and truth on the tracker rig,
    # enough poses drawn that 60 are measured with every reflector seen.
    run = work / "run"
    wirecal.run(
        set=[
            'rig.asset="tracker"',
            'rig.compensation="none"',
            "poses.count=110",
            "identification.splits=[110]",
            'identification.algorithms=["nr"]',
            "outputs.iso9283=false",
            "outputs.rrd=false",
            "outputs.plots=false",
            "targets.count=5",
            "expect=[]",
        ],
        out=run,
    )
    log = wirecal.read_log(run / "log.mcap")
    # FIGAROH's layout has every marker on every row: the poses on which the
    # tracker saw all three reflectors (wirecal keeps the partly sighted
    # ones, NaN for a reflector not seen; FIGAROH refuses them).
    seen = np.all(np.isfinite(log.readings), axis=1)
    if seen.sum() < args.poses:
        sys.exit(f"only {seen.sum()} poses were measured with every reflector seen, fewer than --poses {args.poses}")
    poses, points = log.poses[seen][: args.poses], log.readings[seen][: args.poses]
    model = log.model
    print(f"data: {model}, {args.poses} poses × {len(model.rig.gripper_names)} reflectors ({work})")

    # wirecal: the identification in this process (the readings already in
    # arrays, as FIGAROH's least_squares has them).
    t_identify, fit = median_time(lambda: wirecal.identify(model, poses, points), max(args.repeat, 20))
    # wirecal weights a tracker's points along and across its beam (its
    # distance meter is better than its encoders); FIGAROH's least squares
    # weighs every coordinate alike. The same fit unweighted, FIGAROH's
    # cost: the rig with one σ along and across the beam at every range.
    flat = wirecal.Model(model.robot, unweighted_rig(work))
    assert flat.names == model.names
    # FIGAROH estimates every identifiable parameter; wirecal also holds
    # those the noise would determine worse than their prior: a prior of
    # 1 m / 1 rad holds none, for the like-for-like fit.
    flat_fit = wirecal.identify(flat, poses, points, prior_sigma=np.ones(flat.n_params))
    rms, flat_rms = (float(np.sqrt(np.mean(f.residuals**2))) for f in (fit, flat_fit))
    emax, flat_emax = (float(np.max(np.abs(f.residuals))) for f in (fit, flat_fit))
    t_log = t_replay = None
    if args.wirecal_bin:
        # The points as a real tracker's CSV, imported into a log of their
        # own; then read and identified here, and replayed by a whole
        # process (start, read the log, identify, write the reports).
        sub = work / "points.mcap"
        subprocess.run(
            [str(args.wirecal_bin / "wirecal"), "import", str(write_points(work, poses, points, model)),
             "--robot", "doghi", "--rig", "tracker", "-o", str(sub)],
            check=True, capture_output=True,
        )

        def from_log():
            log = wirecal.read_log(sub)
            return wirecal.identify(log.model, log.poses, log.readings)

        t_log, again = median_time(from_log, max(args.repeat, 20))
        assert np.array_equal(again.params, fit.params), "the imported log identifies differently"
        t_replay, _ = median_time(
            lambda: subprocess.run(
                [str(args.wirecal_bin / "wirecal"), "replay", str(sub), "--out", str(work / "replay")],
                check=True, capture_output=True,
            ),
            args.repeat,
        )

    # FIGAROH: its inputs, then this file in its environment.
    (work / "data.csv").write_text(
        ",".join([f"{c}{k}" for k in (1, 2, 3) for c in "xyz"] + JOINTS) + "\n"
        + "\n".join(",".join(repr(float(v)) for v in row) for row in np.hstack([points, poses])) + "\n"
    )
    urdf = (REPO / "assets" / "robots" / "doghi.urdf").read_text()
    (work / "doghi.urdf").write_text(urdf.replace('<joint name="gripper" type="fixed">', '<joint name="gripper_joint" type="fixed">'))
    marker = "        - ref_joint: q6\n          measurable_dof: [true, true, true, false, false, false]\n"
    (work / "config.yaml").write_text(
        "robot:\n  name: doghi\ntasks:\n  calibration:\n    enabled: true\n    type: calibration\n"
        "    kinematics:\n      base_frame: universe\n      tool_frame: gripper\n"
        f"    joints:\n      active_joints: [{', '.join(JOINTS)}]\n"
        "    parameters:\n      calibration_level: full_params\n      include_non_geometric: false\n"
        "      outlier_threshold: 1.0\n"
        "    measurements:\n      markers:\n" + marker * 3
        + f"    data:\n      source_file: {work / 'data.csv'}\n      number_of_samples: {args.poses}\n"
    )
    fig = None
    if args.figaroh_python:
        subprocess.run(
            [str(args.figaroh_python), str(HERE), "--figaroh-worker", str(work), "--repeat", str(args.repeat)],
            check=True, env={**os.environ, "PYTHONWARNINGS": "ignore"},
        )
        fig = json.loads((work / "figaroh.json").read_text())
    else:
        print("FIGAROH not run: pass --figaroh-python (see this file's docstring)")

    print(f"\n{'':<44} {'parameters':>10} {'RMS [µm]':>12} {'max [µm]':>10} {'time [ms]':>10}")
    print(f"{'wirecal N-R: identify (beam-weighted)':<44} {len(fit.subset):>10} {rms * 1e6:>12.6f} {emax * 1e6:>10.3f} {t_identify * 1e3:>10.2f}")
    print(f"{'wirecal N-R: identify, unweighted':<44} {len(flat_fit.subset):>10} {flat_rms * 1e6:>12.6f} {flat_emax * 1e6:>10.3f}")
    if t_log is not None:
        print(f"{'  read_log + identify (the imported points)':<44} {'':>10} {'':>12} {'':>10} {t_log * 1e3:>10.2f}")
        print(f"{'  wirecal replay, a whole process':<44} {'':>10} {'':>12} {'':>10} {t_replay * 1e3:>10.2f}")
    if fig:
        for label, what in [("own", "its own parameter selection"), ("matched", "parameters matched to wirecal's")]:
            f = fig[label]
            name = f"FIGAROH {fig['version']}, {what}"
            print(f"{name:<44} {f['parameters']:>10} {f['rms'] * 1e6:>12.6f} {f['max'] * 1e6:>10.3f} {f['seconds'] * 1e3:>10.1f}")
            print(f"{'  its least_squares (LM) alone':<44} {'':>10} {f['lm_rms'] * 1e6:>12.6f} {'':>10} {f['lm_seconds'] * 1e3:>10.1f}")
        same = abs(fig["matched"]["rms"] - flat_rms) / flat_rms
        print(f"\nFIGAROH's matched RMS against wirecal's unweighted: relative difference {same:.1e}")
    print(f"times: medians of {args.repeat} runs; FIGAROH's include building its Pinocchio model and reading its CSV")


def unweighted_rig(work: Path):
    """assets/rigs/tracker.toml with one σ along and across the beam at every
    range: wirecal's per-pose whitening is then the identity."""
    import wirecal

    text = (REPO / "assets" / "rigs" / "tracker.toml").read_text()
    for key, value in [("distance_sigma", "7.5e-6"), ("distance_sigma_per_m", "0.0"), ("angle_sigma", "0.0")]:
        lines = [line for line in text.splitlines() if line.startswith(f"{key} ")]
        assert len(lines) == 1, key
        text = text.replace(lines[0], f"{key} = {value}")
    path = work / "tracker-unweighted.toml"
    path.write_text(text)
    return wirecal.Rig.load(path)


def write_points(work: Path, poses, points, model) -> Path:
    """The poses and points in wirecal's points CSV layout (docs/tracker.md), for `wirecal import`."""
    path = work / "points.csv"
    names = model.rig.gripper_names
    rows = ["pose,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,reflector,x_m,y_m,z_m"]
    for k, (q, p) in enumerate(zip(poses, points)):
        for i, name in enumerate(names):
            rows.append(",".join([str(k), *map(repr, map(float, q)), name, *map(repr, map(float, p[3 * i: 3 * i + 3]))]))
    path.write_text("\n".join(rows) + "\n")
    return path


if __name__ == "__main__":
    main()
