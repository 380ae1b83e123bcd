"""The paper's identification (Tiboni & Legnani, Tables 7 and 8) from a
notebook-sized script.

The realistic isotropic rig measures 102 poses on the simulated bench
(scenarios/tables7-8.toml: the sensors compensated on the characterisation
slide, the robot's compliance, scatter and lost motion); the log is read
back, and the rest is done here in Python: what the poses can identify,
Newton-Raphson and the EKF on the 50/52, 80/22 and all-poses splits, and
the paper's indices E_T and E_T^max on the calibration and control sets.
Every estimate is checked against the run's own report.

    pip install ./python
    python python/examples/paper_identification.py [--scenario FILE] [--out DIR]
"""

import argparse
from pathlib import Path

import numpy as np

import wirecal

HERE = Path(__file__).resolve().parent


def indices(fit, poses, readings):
    """E_T (RMS) and E_T^max (largest |error|) of the fitted model on a set, mm."""
    e = readings - fit.predict(poses)
    return np.sqrt(np.mean(e**2)) * 1e3, np.max(np.abs(e)) * 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=HERE.parents[1] / "scenarios" / "tables7-8.toml")
    ap.add_argument("--out", type=Path, default=Path("out/python-tables7-8"))
    args = ap.parse_args()

    # The bench run (what `wirecal run scenarios/tables7-8.toml` does), no ISO test.
    report = wirecal.run(args.scenario, set={"outputs.iso9283": False}, out=args.out)
    log = wirecal.read_log(args.out / "log.mcap", compensation=args.out / "compensation.toml")
    model = log.model
    print(f"{log.model}: {len(log.poses)} poses measured of {len(log.poses) + len(report['infeasible'])}")

    # What the complete set can identify (paper §IV): rank and the gauge.
    a = wirecal.identifiability(model, log.poses)
    print(f"\nidentifiable: {a.rank} of {len(a.names)} parameters; held at nominal: {' '.join(a.fixed)}")
    for c in a.null_space:
        print(f"  {c['gauge']:<14} {c['text']}")

    # The run's splits and settings (priority, noise, the EKF's prior).
    cal = log.scenario().calibration(model, len(log.poses))
    n_all = len(log.poses)
    e0 = log.readings - model.readings(log.poses)
    print("\nTable 7: before calibration (nominal model)")
    print(f"  {'poses':<8} {'E_T [mm]':>9} {'E_T^max [mm]':>13}")
    for n in cal["splits"]:
        print(f"  {n:<8} {np.sqrt(np.mean(e0[:n] ** 2)) * 1e3:9.3f} {np.max(np.abs(e0[:n])) * 1e3:13.3f}")

    print("\nTable 8: after calibration, calibration set / control set")
    print(f"  {'split':<8} {'method':<6} {'E_T [mm]':>17} {'E_T^max [mm]':>17}")
    for n, split in zip(cal["splits"], report["splits"]):
        for estimator, run in zip(cal["estimators"], split["runs"]):
            fit = wirecal.identify(model, log.poses[:n], log.readings[:n], estimator=estimator, **cal["settings"])
            # The same call as the run's: the same estimate, bit for bit.
            assert fit.parameters == run["parameters"], "the estimate differs from the run's report"
            et, etmax = indices(fit, log.poses[:n], log.readings[:n])
            if n < n_all:
                ct, ctmax = indices(fit, log.poses[n:], log.readings[n:])
                et_s, etmax_s = f"{et:.3f} / {ct:.3f}", f"{etmax:.3f} / {ctmax:.3f}"
            else:
                et_s, etmax_s = f"{et:.3f} / -", f"{etmax:.3f} / -"
            print(f"  {f'{n}/{n_all - n}':<8} {estimator:<6} {et_s:>17} {etmax_s:>17}")

    # The identified robot of the complete set, N-R, as changes from nominal ± σ.
    fit = wirecal.identify(model, log.poses, log.readings, **cal["settings"])
    print(f"\n{fit.summary.report()}")
    print("joint-axis errors (N-R, all poses), change from nominal ± 1σ:")
    # The first 24 parameters are the six joint axes' (a, b, alpha, beta each).
    for p in sorted((p for p in fit.parameters if p["status"] == "identified"), key=lambda p: model.index(p["name"])):
        if model.index(p["name"]) < 24:
            unit = "mrad" if p["name"].startswith(("alpha", "beta")) else "mm"
            print(f"  {p['name']:<7} {(p['estimate'] - p['nominal']) * 1e3:+8.3f} ± {p['sigma'] * 1e3:.3f} {unit}")
    print(f"\nthe run's folder: {args.out} (report.md has the same tables)")


if __name__ == "__main__":
    main()
