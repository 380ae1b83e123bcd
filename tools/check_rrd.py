#!/usr/bin/env python3
"""Checks a wirecal Rerun recording with rerun's own RRD reader.

Run through tools/check_rrd.sh, which installs rerun-sdk==0.36.3 and passes
the output of `rerun rrd print`. Asserts the entity paths of wirecal's layout
(src/viz/mod.rs) and their time points; exits non-zero naming what is missing.
"""

import argparse
import collections
import re
import sys

from rerun.experimental import RrdReader

JOINTS = 6
CALIBRATION = ["cost", "log10_cost", "e_t_mm", "step_norm"]


def parse_args():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("file")
    p.add_argument("--print-output", help="`rerun rrd print` output to cross-check entities")
    p.add_argument("--sensors", required=True, help="sensor names, comma-separated (S1,S2,…)")
    p.add_argument("--visits", type=int, default=0,
                   help="the true robot must be drawn at every pose index 0..VISITS-1")
    p.add_argument("--first-visit", type=int, default=0,
                   help="index of the first visit (0 when the zeroing visit is recorded, else 1)")
    p.add_argument("--samples", type=int, default=0,
                   help="a replay: the nominal robot at this many sim_time points (one per log sample)")
    p.add_argument("--variants", default="truth,nominal,identified",
                   help="robots drawn (truth, nominal, identified)")
    p.add_argument("--measured", type=int, default=0,
                   help="poses with residuals before/after calibration (0: no identification)")
    p.add_argument("--infeasible", type=int, default=0,
                   help="at least this many infeasible poses in the event log")
    return p.parse_args()


class Checker:
    def __init__(self, path):
        self.chunks = {}
        for c in RrdReader(path).stream():
            self.chunks.setdefault(c.entity_path, []).append(c)
        self.failures = []

    def fail(self, msg):
        self.failures.append(msg)

    def columns(self, entity, column, static=None):
        """All rows of `column` at `entity`, with their time points."""
        rows = []
        for c in self.chunks.get(entity, []):
            if static is not None and c.is_static != static:
                continue
            rb = c.to_record_batch()
            if column not in rb.schema.names:
                continue
            times = {t: rb.column(t).to_pylist() for t in c.timeline_names if t in rb.schema.names}
            values = rb.column(column).to_pylist()
            for i, v in enumerate(values):
                if v is None:
                    continue
                rows.append(({t: ts[i] for t, ts in times.items()}, v))
        return rows

    def require(self, entity, column, static=None):
        rows = self.columns(entity, column, static)
        if not rows:
            kind = {None: "", True: "static ", False: "temporal "}[static]
            self.fail(f"missing {kind}{column} at {entity}")
        return rows

    def times(self, entity, column, timeline):
        return [t[timeline] for t, _ in self.columns(entity, column, False) if timeline in t]


def rows(path):
    """Every row of a recording as (entity, static, time points, values), without row ids."""
    out = collections.Counter()
    for c in RrdReader(path).stream():
        rb = c.to_record_batch()
        times = [t for t in c.timeline_names if t in rb.schema.names and t != "log_time"]
        data = [n for n in rb.schema.names if n not in c.timeline_names and "RowId" not in n]
        cols = {n: rb.column(n).to_pylist() for n in times + data}
        for i in range(c.num_rows):
            key = tuple((t, str(cols[t][i])) for t in sorted(times))
            values = tuple((n, repr(cols[n][i])) for n in sorted(data) if cols[n][i] is not None)
            out[(c.entity_path, c.is_static, key, values)] += 1
    return out


def compare(a, b):
    ra, rb = rows(a), rows(b)
    only_a, only_b = ra - rb, rb - ra
    if only_a or only_b:
        for label, extra in ((a, only_a), (b, only_b)):
            for (entity, _, key, _), n in list(extra.items())[:5]:
                print(f"check_rrd: only in {label}: {n}× {entity} at {dict(key)}", file=sys.stderr)
        print(f"check_rrd: {a} and {b} differ ({sum(only_a.values())} and {sum(only_b.values())} rows unmatched)",
              file=sys.stderr)
        sys.exit(1)
    print(f"check_rrd: {a} and {b} hold the same {sum(ra.values())} rows")


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--compare":
        compare(sys.argv[2], sys.argv[3])
        return
    a = parse_args()
    sensors = a.sensors.split(",")
    variants = a.variants.split(",")
    ck = Checker(a.file)

    ck.require("/world", "ViewCoordinates:xyz", static=True)
    if not any(e.startswith("/world/base/") for e in ck.chunks):
        ck.fail("missing the robot base under /world/base")

    for v in variants:
        root = f"/world/{v}"
        for j in range(1, JOINTS + 1):
            link = f"{root}/link{j}"
            if not any(e.startswith(link + "/") for e in ck.chunks):
                ck.fail(f"missing the shapes of {link}")
            ck.require(link, "Transform3D:translation", static=False)
            ck.require(link, "Transform3D:quaternion", static=False)
        ck.require(f"{root}/gripper", "Transform3D:translation", static=False)
        for _, labels in ck.require(f"{root}/gripper/points", "Points3D:labels", static=True):
            if not labels:
                ck.fail(f"{root}/gripper/points has no labels")
        ck.require(f"{root}/nozzles", "Points3D:positions", static=True)
        for _, strips in ck.require(f"{root}/wires", "LineStrips3D:strips", static=False):
            if len(strips) != len(sensors):
                ck.fail(f"{root}/wires: a row has {len(strips)} strips, expected {len(sensors)}")
                break

    if "truth" in variants:
        ck.require("/world/truth/guides", "LineStrips3D:strips", static=True)
        poses = ck.times("/world/truth/link1", "Transform3D:translation", "pose")
        expected = set(range(a.first_visit, a.first_visit + a.visits))
        if set(poses) != expected:
            missing = sorted(expected - set(poses))[:10]
            extra = sorted(set(poses) - expected)[:10]
            ck.fail(f"/world/truth/link1 pose time points: missing {missing}, unexpected {extra}")
        sim = ck.times("/world/truth/link1", "Transform3D:translation", "sim_time")
        if len(sim) < a.visits:
            ck.fail(f"/world/truth/link1 has {len(sim)} sim_time points, expected ≥ {a.visits}")
        for s in sensors:
            ck.require(f"/sensors/tension/{s}", "Scalars:scalars", static=False)
            ck.require(f"/sensors/reading/{s}", "Scalars:scalars", static=False)
        labels = [lab for _, row in ck.columns("/world/truth/wires", "LineStrips3D:labels")
                  for lab in row]
        marked = [lab for lab in labels if "✗" in lab]
        if a.infeasible and not marked:
            ck.fail("no wire of /world/truth/wires is marked infeasible with a reason")

    if a.samples:
        sim = [t["sim_time"] for t, _ in ck.columns("/world/nominal/link1", "Transform3D:translation", False)
               if "pose" not in t]
        if len(set(sim)) != a.samples:
            ck.fail(f"/world/nominal/link1 has {len(set(sim))} sample time points, expected {a.samples}")
        for s in sensors:
            ck.require(f"/sensors/reading/{s}", "Scalars:scalars", static=False)

    warnings = [t for _, t in ck.columns("/events", "TextLog:level") if t and t[0] == "WARN"]
    if len(warnings) < a.infeasible:
        ck.fail(f"/events has {len(warnings)} warnings, expected ≥ {a.infeasible} infeasible poses")

    if a.measured:
        costs = []
        for name in CALIBRATION:
            rows = ck.require(f"/calibration/{name}", "Scalars:scalars", static=False)
            its = [t.get("iteration") for t, _ in rows]
            if any(set(t) != {"iteration"} for t, _ in rows):
                ck.fail(f"/calibration/{name} is on other timelines than `iteration`")
            first = 1 if name == "step_norm" else 0
            if its and its != list(range(first, first + len(its))):
                ck.fail(f"/calibration/{name}: iterations {its[:5]}…, expected {first}, {first + 1}, …")
            if name == "cost":
                costs = [v[0] for _, v in rows]
        if len(costs) < 2 or any(b > c for c, b in zip(costs, costs[1:])):
            ck.fail(f"/calibration/cost does not decrease over ≥ 1 iteration: {costs[:5]}")
        ck.require("/calibration/report", "TextDocument:text", static=True)
        for when in ["before", "after"]:
            ck.require(f"/residuals/rms_{when}_mm", "BarChart:values", static=True)
        rms = {}
        for when in ["before", "after"]:
            total = 0.0
            for s in sensors:
                rows = ck.require(f"/residuals/{when}/{s}", "Scalars:scalars", static=False)
                if len({t.get("pose") for t, _ in rows}) != a.measured:
                    ck.fail(f"/residuals/{when}/{s}: {len(rows)} poses, expected {a.measured}")
                total += sum(v[0] ** 2 for _, v in rows)
            rms[when] = (total / max(1, a.measured * len(sensors))) ** 0.5
        if not rms["after"] < rms["before"]:
            ck.fail(f"residual RMS after calibration {rms['after']:.4g} mm is not below before {rms['before']:.4g} mm")

    if a.print_output:
        printed = set(re.findall(r" - (/\S*) - ", open(a.print_output, encoding="utf-8").read()))
        missing = sorted(set(ck.chunks) - printed)
        if missing:
            ck.fail(f"`rerun rrd print` does not list {missing[:5]}")

    if ck.failures:
        for f in ck.failures:
            print(f"check_rrd: {a.file}: {f}", file=sys.stderr)
        sys.exit(1)
    entities = len(ck.chunks)
    chunks = sum(len(c) for c in ck.chunks.values())
    print(f"check_rrd: {a.file}: OK ({entities} entities, {chunks} chunks, {a.visits} visits, "
          f"{a.samples} samples, {a.measured} measured poses, variants {','.join(variants)})")


if __name__ == "__main__":
    main()
