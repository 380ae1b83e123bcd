#!/usr/bin/env python3
"""CI's read-back of the command outputs: each check asserts what its command runs for.

  check_outputs.py same-splits RUN/report.json REPLAY/report.json
      the replayed log, with the run's compensation table, gives the run's own
      figures: every split's counts and E_T statistics, exactly.
  check_outputs.py design DESIGN/design.json
      each layout's rank is its parameter count less the 12 the readings cannot
      see (the gauge: 6 of the world frame, 6 of the gripper's; 9 when the
      rig's wires end at eyelets, which make the gripper frame's rotation
      observable), and the synthesised layout is isotropic at home to rounding.
  check_outputs.py plan PLAN/plan.json CANDIDATES
      every rejected candidate has a reason (one pose may have several), the subset has
      the rank, and the exchange's grid is no worse than the greedy start and
      better than the best of the random grids on the objective it optimised.
  check_outputs.py characterisation CHARAC/characterisation.json SENSOR DEGREE
      the bench chose the documented polynomial degree, and its residual RMS is
      in the documented 0.09-0.12 mm (docs/compensation.md).
"""
import json
import os
import xml.etree.ElementTree as ET
import sys

GAUGE = 12


def fail(msg):
    sys.exit(f"check_outputs: {msg}")


def load(path):
    with open(path) as f:
        return json.load(f)


def same_splits(run_path, replay_path):
    run, replay = load(run_path), load(replay_path)
    if run["poses"] != replay["poses"]:
        fail(f"{replay_path}: {replay['poses']} poses, the run measured {run['poses']}")
    if len(run["splits"]) != len(replay["splits"]):
        fail(f"{replay_path}: {len(replay['splits'])} splits, the run has {len(run['splits'])}")
    compared = 0
    for k, (a, b) in enumerate(zip(run["splits"], replay["splits"])):
        for key in sorted((set(a) | set(b)) - {"runs"}):
            if a.get(key) != b.get(key):
                fail(f"split {k}: {key} differs between the run and the replay")
            compared += 1
        # The replay runs the estimators it is asked for (N-R by default).
        runs = {r["method"]: r for r in a["runs"]}
        if not b["runs"]:
            fail(f"split {k}: the replay identified nothing")
        for rb in b["runs"]:
            ra = runs.get(rb["method"])
            if ra != rb:
                fail(f"split {k}, {rb['method']}: the replay's identification differs from the run's")
            compared += 1
    print(f"check_outputs: replay equals the run ({len(run['splits'])} splits, {compared} fields)")


def has_eyelets(rig_toml):
    """Whether a rig asset ends any wire at an eyelet off its gripper point."""
    import tomllib
    with open(rig_toml, "rb") as f:
        rig = tomllib.load(f)
    return any(any(v != 0 for v in s.get("eyelet", [0, 0, 0])) for s in rig.get("sensor", []))


def design(path):
    d = load(path)
    folder = os.path.dirname(path)
    repo = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    for layout in d["layouts"]:
        obs = layout["observability"]
        written = os.path.join(folder, "rigs", f"{layout['label']}.toml")
        shipped = os.path.join(repo, "assets", "rigs", f"{layout['asset']}.toml")
        asset = written if os.path.exists(written) else shipped
        gauge = GAUGE - 3 if has_eyelets(asset) else GAUGE
        expected = obs["parameters"] - gauge
        if obs["rank"] != expected:
            fail(f"{layout['label']}: rank {obs['rank']}, expected {obs['parameters']} - {gauge} = {expected}")
    synth = [l for l in d["layouts"] if l["label"].endswith("-synth")]
    if not synth:
        fail(f"{path}: no synthesised layout")
    for l in synth:
        if l["home_isotropy"]["residual"] >= 1e-12:
            fail(f"{l['label']}: isotropy residual {l['home_isotropy']['residual']:.3e} at home, expected < 1e-12")
    # Each layout's rig picture (docs/design.md) is beside design.json, well-formed, and has its wires.
    for l in d["layouts"]:
        if not l.get("picture"):
            fail(f"{l['label']}: no rig picture")
        svg = ET.parse(os.path.join(folder, l["picture"])).getroot()
        wires = [e for e in svg.iter("{http://www.w3.org/2000/svg}polyline")]
        # Two views, the home pose and the shown one: four lines per sensor.
        if len(wires) != 4 * l["sensors"]:
            fail(f"{l['label']}: {len(wires)} wires drawn in {l['picture']}, expected 4 × {l['sensors']}")
    print(f"check_outputs: {len(d['layouts'])} layouts, ranks = parameters less the gauge, each drawn")


def plan(path, candidates):
    p = load(path)["plan"]
    # A rejected pose counts once under each of its reasons.
    rejected = candidates - p["feasible"]
    reasons = p["rejected"].values()
    if p["candidates"] != candidates or not (max(reasons, default=0) <= rejected <= sum(reasons)):
        fail(f"{path}: {p['feasible']} feasible of {p['candidates']} (asked for {candidates}), reasons {p['rejected']}")
    opt, greedy = p["optimised"], p["greedy"]
    if opt["rank"] != len(p["subset"]):
        fail(f"{path}: rank {opt['rank']} for a subset of {len(p['subset'])}")
    # The objective the exchange optimised (p["objective"], e.g. o1, with one
    # column scaling for every grid), not the identifier's own-scaled index of
    # the same name, which an improving exchange may still lower a little.
    name = p["objective"]
    random_best = p["random"]["indices"]["objective"]["max"]
    if not (opt["objective"] >= greedy["objective"] and opt["objective"] > random_best):
        fail(f"{path}: {name} objective {opt['objective']:.4e} (greedy {greedy['objective']:.4e}, best random {random_best:.4e})")
    print(f"check_outputs: plan {name} objective {opt['objective']:.4e} >= greedy {greedy['objective']:.4e} > best random {random_best:.4e}")


def characterisation(path, sensor, degree):
    c = load(path)
    found = [s for s in c["sensors"] if s["sensor"] == sensor]
    if len(found) != 1:
        fail(f"{path}: {len(found)} entries for sensor {sensor}")
    s = found[0]
    if s["degree"] != degree:
        fail(f"{path}: {sensor} fitted with degree {s['degree']}, expected {degree}")
    rms = s["residual_rms_m"]
    if not 0.09e-3 <= rms <= 0.12e-3:
        fail(f"{path}: {sensor} residual RMS {rms * 1e3:.4f} mm, expected 0.09-0.12 mm (docs/compensation.md)")
    print(f"check_outputs: {sensor} degree {degree}, residual RMS {rms * 1e3:.4f} mm")


def main(argv):
    cmds = {
        "same-splits": (same_splits, [str, str]),
        "design": (design, [str]),
        "plan": (plan, [str, int]),
        "characterisation": (characterisation, [str, str, int]),
    }
    if len(argv) < 2 or argv[1] not in cmds:
        sys.exit(__doc__)
    f, types = cmds[argv[1]]
    if len(argv) - 2 != len(types):
        sys.exit(__doc__)
    f(*(t(a) for t, a in zip(types, argv[2:])))


if __name__ == "__main__":
    main(sys.argv)
