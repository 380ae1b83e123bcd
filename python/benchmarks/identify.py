"""One Newton-Raphson identification through the front door from Python:
the isotropic rig on 102 poses, noise-free readings of a perturbed truth,
the same data as `cargo bench --no-default-features --bench identify`'s
`front_door_nr_isotropic6_102poses` (poses::uniform(workspace, 102, 1),
truth::draw(DEFAULT, 1)), so the two figures differ by the crossing alone.

    pip install ./python            # release, as a user installs it
    python python/benchmarks/identify.py [--seconds 10]

Prints the median, the quartiles and the minimum of the call's time over
batches (each batch's mean), and what the crossing alone costs: the arrays
in (a readings call on one pose) and the result out (its attributes)."""

import argparse
import statistics
import time

import numpy as np

import wirecal


def batches(f, seconds, per_batch):
    times = []
    end = time.perf_counter() + seconds
    while time.perf_counter() < end or len(times) < 5:
        t0 = time.perf_counter()
        for _ in range(per_batch):
            f()
        times.append((time.perf_counter() - t0) / per_batch)
    return times


def show(label, times):
    q = statistics.quantiles(times, n=4)
    print(
        f"{label:<40} median {statistics.median(times) * 1e3:8.4f} ms"
        f"  (quartiles {q[0] * 1e3:.4f}–{q[2] * 1e3:.4f}, min {min(times) * 1e3:.4f}; {len(times)} batches)"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="measuring time per figure")
    args = ap.parse_args()
    model = wirecal.Model("doghi", "isotropic")
    poses = model.uniform_poses(102, seed=1)
    readings = model.readings(poses, wirecal.draw_truth(model, seed=1))
    fit = wirecal.identify(model, poses, readings)
    assert fit.summary.converged
    print(f"wirecal {wirecal.__version__}: {fit}")
    # Warm up, then time.
    batches(lambda: wirecal.identify(model, poses, readings), 1.0, 10)
    show("identify (N-R, 102 poses)", batches(lambda: wirecal.identify(model, poses, readings), args.seconds, 10))
    show("  with params, sigma, summary read", batches(
        lambda: (lambda f: (f.params, f.sigma, f.summary.final_rms))(wirecal.identify(model, poses, readings)),
        args.seconds, 10))
    one = np.ascontiguousarray(poses[0])
    show("a crossing: readings at one pose", batches(lambda: model.readings(one), args.seconds / 2, 1000))


if __name__ == "__main__":
    main()
