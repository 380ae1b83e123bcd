#!/usr/bin/env python3
"""Hostile-input probe of every wirecal command (issue 34), run by hand.

    python3 tools/probe.py [--bin target/debug/wirecal] [--jobs 2] [--only WORD]

Builds a few hundred hostile inputs in a scratch folder (mutated URDFs and
meshes, scenario overrides, flags, CSVs, logs, shard files, in-place outputs)
and runs each command on them under a timeout. Each case says what it
expects: `refuse` (a named error: exit 2..6 with `wirecal:` on stderr),
`ok` (exit 0) or `any` (either, but no crash). Outcomes:

    ok / refused      as expected
    PANIC             exit 101 or "panicked" on stderr
    ABORT             killed by a signal (stack overflow, out of memory)
    HANG              still running after the timeout
    SILENT            exit 0 where a refusal was expected (a silent answer)
    WRONG             refused where success was expected
    stopped           a case that signals its run: exit 128 + the signal, as expected
    UNCLEAR           refused without naming what the case says it must name
    LOST              the case's check of the files after it failed

Prints one line per case that is not as expected and a table of cases per
command and outcome; exits 1 when any case is PANIC, ABORT, HANG or SILENT.
"""

import argparse
import collections
import concurrent.futures
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOGHI = os.path.join(ROOT, "assets", "robots", "doghi.urdf")


class Case:
    def __init__(self, command, name, args, expect, timeout=60, setup=None, after=None, says=None, kill=None):
        self.command, self.name, self.args = command, name, args
        self.expect, self.timeout, self.setup, self.after = expect, timeout, setup, after
        # says: text the refusal must hold; kill: (signal, when its .partial folder has been there this long, s).
        self.says, self.kill = says, kill


def stl_binary(triangles):
    out = bytearray(80) + struct.pack("<I", len(triangles))
    for tri in triangles:
        out += struct.pack("<3f", 0, 0, 0)
        for v in tri:
            out += struct.pack("<3f", *v)
        out += b"\0\0"
    return bytes(out)


TETRA = [
    [(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0)],
    [(0, 0, 0), (0, 0.1, 0), (0, 0, 0.1)],
    [(0, 0, 0), (0, 0, 0.1), (0.1, 0, 0)],
    [(0.1, 0, 0), (0, 0.1, 0), (0, 0, 0.1)],
]
NAN = float("nan")
INF = float("inf")

MESHES = {
    "tetra.stl": (stl_binary(TETRA), "ok"),
    "one-point-triangle.stl": (stl_binary([[(0.1, 0.1, 0.1)] * 3]), "ok"),
    "flat.stl": (stl_binary([[(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0)], [(0.1, 0.1, 0), (0.1, 0, 0), (0, 0.1, 0)]]), "ok"),
    "collinear.stl": (stl_binary([[(0, 0, 0), (0.1, 0, 0), (0.2, 0, 0)]]), "ok"),
    "nan.stl": (stl_binary([[(NAN, 0, 0), (0.1, 0, 0), (0, 0.1, 0)]] + TETRA), "refuse"),
    "inf.stl": (stl_binary([[(INF, 0, 0), (0.1, 0, 0), (0, 0.1, 0)]] + TETRA), "refuse"),
    "huge.stl": (stl_binary([[(1e30, 0, 0), (0.1, 0, 0), (0, 0.1, 0)]] + TETRA), "refuse"),
    "mm.stl": (stl_binary([[(x * 1e3, y * 1e3, z * 1e3) for (x, y, z) in t] for t in TETRA]), "refuse"),
    "empty.stl": (stl_binary([]), "ok"),
    "truncated.stl": (stl_binary(TETRA)[:100], "ok"),
    "garbage.stl": (b"\xff" * 300, "ok"),
    "ascii.stl": (b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n", "ok"),
    "two-vertices.obj": (b"v 0 0 0\nv 0.1 0 0\nf 1 2 1\n", "ok"),
    "nan.obj": (b"v nan 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\n", "any"),
    "tetra.obj": (b"v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n", "ok"),
    "empty.obj": (b"", "ok"),
    "bad-index.obj": (b"v 0 0 0\nf 1 2 3\n", "ok"),
    "mesh.dae": (b"<COLLADA/>", "ok"),
}
SCALES = {"0 0 0": "refuse", "NaN 1 1": "refuse", "1e309 1 1": "refuse", "-1 1 1": "ok",
          "1e-300 1 1": "ok", "0.001 0.001 0.001": "ok", "1e7 1 1": "refuse", "1 1": "refuse"}


def urdf_text():
    with open(DOGHI) as f:
        return f.read()


def joint_block(text, name):
    start = text.index(f'<joint name="{name}"')
    return start, text.index("</joint>", start)


def mutate_joint(text, name, pattern, repl):
    a, b = joint_block(text, name)
    block = re.sub(pattern, repl, text[a:b], count=1)
    return text[:a] + block + text[b:]


def mutate_link(text, name, pattern, repl):
    a = text.index(f'<link name="{name}"')
    b = text.index("</link>", a)
    return text[:a] + re.sub(pattern, repl, text[a:b], count=1) + text[b:]


def urdf_cases(scratch):
    base = urdf_text()
    cases = []

    def add(name, text, expect, commands=("identifiability",)):
        path = os.path.join(scratch, "urdf", name + ".urdf")
        with open(path, "w") as f:
            f.write(text)
        for c in commands:
            cases.append(Case(c, "urdf " + name, robot_args(c, path, scratch), expect))

    add("stock", base, "ok", ("identifiability", "design-rig", "correct"))
    for j in ["q1", "q2", "q3", "q4", "q5", "q6"]:
        for v, e in [("NaN 0 0", "refuse"), ("inf 0 0", "refuse"), ("1e200 0 0", "refuse"),
                     ("1e5 0 0", "refuse"), ("0.1 0.2 0.3", "ok")]:
            add(f"{j}-xyz-{v}", mutate_joint(base, j, r'xyz="[^"]*"', f'xyz="{v}"'), e)
        for v, e in [("NaN 0 0", "refuse"), ("1e309 0 0", "refuse"), ("0 0 1e20", "any")]:
            add(f"{j}-rpy-{v}", mutate_joint(base, j, r'rpy="[^"]*"', f'rpy="{v}"'), e)
        for v, e in [("1e308 1e308 0", "ok"), ("0 0 0", "refuse"), ("NaN 0 1", "refuse"),
                     ("1e-320 0 0", "any"), ("inf 0 0", "refuse")]:
            add(f"{j}-axis-{v}", mutate_joint(base, j, r'<axis xyz="[^"]*"', f'<axis xyz="{v}"'), e)
        for lo, hi, e in [("-1e300", "1e300", "refuse"), ("NaN", "1", "refuse"), ("1", "-1", "refuse"),
                          ("-1e3", "1e3", "refuse"), ("-6.28", "6.28", "ok")]:
            t = mutate_joint(base, j, r'lower="[^"]*"', f'lower="{lo}"')
            add(f"{j}-limit-{lo}-{hi}", mutate_joint(t, j, r'upper="[^"]*"', f'upper="{hi}"'), e)
        add(f"{j}-mimic", mutate_joint(base, j, r"<axis", '<mimic joint="q1"/><axis'), "refuse")
        # Any serial chain reads since issue 32, a prismatic joint too; but the probe's 6R rig
        # gives that joint's home and workspace in degrees: refused, naming `prismatic_joints`.
        add(f"{j}-prismatic", mutate_joint(base, j, r'type="revolute"', 'type="prismatic"'), "refuse")
    for l in ["link1", "link2", "link3", "link4", "link5", "link6"]:
        for m, e in [("1e308", "refuse"), ("1e300", "refuse"), ("-1", "refuse"), ("NaN", "refuse"),
                     ("inf", "refuse"), ("0", "any"), ("500", "ok")]:
            add(f"{l}-mass-{m}", mutate_link(base, l, r'<mass value="[^"]*"', f'<mass value="{m}"'), e)
        add(f"{l}-inertia-1e300", mutate_link(base, l, r'ixx="[^"]*"', 'ixx="1e300"'), "refuse")
        add(f"{l}-inertial-origin-nan", mutate_link(base, l, r'<origin xyz="[^"]*"', '<origin xyz="NaN 0 0"'), "refuse")
        add(f"{l}-collision-origin-1e200", mutate_link(base, l, r'<collision><origin xyz="[^"]*"', '<collision><origin xyz="1e200 0 0"'), "refuse")
        add(f"{l}-sphere-radius-1e300", mutate_link(base, l, r'<sphere radius="[^"]*"', '<sphere radius="1e300"'), "refuse")
    # Structure.
    add("duplicate-link", base.replace("</robot>", '<link name="link3"/></robot>'), "refuse")
    add("duplicate-joint", base.replace("</robot>", '<link name="extra"/><joint name="q2" type="fixed"><parent link="base"/><child link="extra"/></joint></robot>'), "refuse")
    add("undeclared-child", mutate_joint(base, "q3", r'<child link="[^"]*"', '<child link="ghost"'), "refuse")
    add("loop", base.replace("</robot>", '<joint name="back" type="fixed"><parent link="gripper"/><child link="base"/></joint></robot>'), "refuse")
    for depth, e in [(10, "ok"), (100, "refuse"), (10000, "refuse"), (100000, "refuse")]:
        add(f"nested-{depth}", base.replace("</robot>", "<x>" * depth + "</x>" * depth + "</robot>"), e)
    add("comment-with-tags", base.replace("</robot>", "<!-- <a><b><c> -->" * 100 + "</robot>"), "ok")
    add("not-xml", "hello", "refuse")
    add("empty", "", "refuse")
    add("binary", "\x00\x01\x02" * 100, "refuse")
    add("no-joints", '<robot name="r"><link name="a"/></robot>', "refuse")
    add("entity", '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><robot name="&b;"><link name="a"/></robot>', "refuse")
    # Meshes beside the XML.
    mesh_dir = os.path.join(scratch, "urdf")
    for file, (data, e) in MESHES.items():
        with open(os.path.join(mesh_dir, file), "wb") as f:
            f.write(data)
        t = mutate_link(base, "link3", r"<collision>", f'<collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="{file}"/></geometry></collision><collision>')
        add(f"mesh-{file}", t, e, ("identifiability", "correct", "plan-poses"))
    for scale, e in SCALES.items():
        t = mutate_link(base, "link3", r"<collision>", f'<collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="tetra.stl" scale="{scale}"/></geometry></collision><collision>')
        add(f"mesh-scale-{scale}", t, e, ("identifiability", "correct"))
    t = mutate_link(base, "link3", r"<collision>", '<collision><geometry><mesh filename="package://../../etc/passwd"/></geometry></collision><collision>')
    add("mesh-package-escape", t, "ok")
    t = mutate_link(base, "link3", r"<collision>", '<collision><geometry><mesh filename="file:///dev/zero"/></geometry></collision><collision>')
    add("mesh-dev-zero", t, "any")
    return cases


def robot_args(command, path, scratch):
    if command == "identifiability":
        return ["identifiability", "--robot", path, "--poses", "30"]
    if command == "design-rig":
        return ["design-rig", "--robot", path, "--poses", "30", "--split", "20", "--out", os.path.join(scratch, "out", "dr")]
    if command == "plan-poses":
        return ["plan-poses", "--set", f'robot.asset="{path}"', "-n", "20", "--candidates", "300", "--out", os.path.join(scratch, "out", "pp")]
    if command == "correct":
        return ["correct", os.path.join(scratch, "targets.csv"), "--robot", path, "--nominal", DOGHI, "-o", os.path.join(scratch, "out", "corrected.csv")]
    raise ValueError(command)


# Scenario overrides on `run --quick` (refused ones never simulate).
SETS = [
    ("physics.hold_time=1e7", "refuse"), ("physics.max_joint_speed=1e-12", "refuse"),
    ("physics.dt=1e-12", "refuse"), ("physics.dt=nan", "refuse"), ("physics.dt=-1", "refuse"),
    ("physics.move_dt=1e-12", "refuse"), ("physics.hold_dt=1e-12", "refuse"),
    ("physics.sample_rate=1e12", "refuse"), ("physics.sample_rate=0", "refuse"),
    ("physics.max_joint_accel=1e-300", "refuse"), ("physics.max_settle_steps=100000000000", "refuse"),
    ("physics.solver_iterations=1000000000", "refuse"), ("physics.damping_ratio=1e300", "refuse"),
    ("physics.joint_repeatability=[1e3,0,0,0,0,0]", "refuse"), ("physics.lost_motion=[1,0,0,0,0,0]", "refuse"),
    ("physics.stiffness=[1e300,5e4,5e4,5e4,5e4,5e4]", "refuse"), ("physics.wire_clearance=10", "refuse"),
    ("identification.noise_mm=1e308", "refuse"), ("identification.noise_mm=-1", "refuse"),
    ("identification.max_iterations=1000000000", "refuse"), ("identification.outlier_sigma=nan", "refuse"),
    ("identification.rtol=2", "refuse"), ("identification.splits=[0]", "refuse"),
    ("identification.splits=[1000000]", "refuse"), ("identification.algorithms=[]", "refuse"),
    ('name=""', "refuse"), ('name="../escape"', "refuse"), ('name="."', "refuse"), ('name="a/b"', "refuse"),
    ("poses.count=0", "refuse"), ("poses.count=100000000", "refuse"), ("poses.count=-1", "refuse"),
    ("truth.translation_mm=1e300", "refuse"), ("truth.translation_mm=nan", "refuse"), ("truth.rotation_mrad=-1", "refuse"),
    ("seed=-1", "refuse"), ("seed=1e3", "refuse"), ("targets.count=100000000", "refuse"),
    ("iso9283.cycles=1000000000", "refuse"), ("nonexistent.key=1", "refuse"), ("physics=3", "refuse"),
    ('robot.asset="/etc/passwd"', "refuse"), ('robot.asset="/nonexistent.urdf"', "refuse"),
    ('rig.asset="/dev/null"', "refuse"), ('rig.compensation="/dev/null"', "refuse"),
    ("rig.hardware.drum_radius=1e-300", "refuse"), ("rig.hardware.drum_radius=1e300", "refuse"),
    ("rig.hardware.sample_noise=1e9", "refuse"), ("rig.hardware.gain_sigma=10", "refuse"),
    ("rig.hardware.counts_per_rev=0", "refuse"), ("rig.hardware.repeatability=nan", "refuse"),
    ('poses.file="/nonexistent.toml"', "refuse"), ("physics.dt=0.0005", "any"),
]


def run_cases(scratch):
    out = os.path.join(scratch, "out", "run")
    cases = [Case("run", "set " + s, ["run", "--quick", "--set", s, "--out", out], e, timeout=120) for s, e in SETS]
    cases += [
        Case("run", "no such scenario", ["run", "/nonexistent.toml"], "refuse"),
        Case("run", "scenario is a folder", ["run", scratch], "refuse"),
        Case("run", "scenario is /dev/null", ["run", "/dev/null", "--out", out], "refuse"),
        Case("run", "shard 0/2", ["run", "--shard", "0/2", "--out", out], "refuse"),
        Case("run", "shard 1/1e12", ["run", "--shard", "1/1000000000000", "--out", out], "refuse"),
        Case("run", "shard 3/2", ["run", "--shard", "3/2", "--out", out], "refuse"),
        Case("run", "seed huge", ["run", "--seed", "99999999999999999999", "--out", out], "refuse"),
        Case("run", "out is a file", ["run", "--quick", "--out", os.path.join(scratch, "targets.csv")], "refuse"),
        Case("run", "out is /", ["run", "--quick", "--out", "/"], "refuse"),
        Case("run", "out symlink loop", ["run", "--quick", "--out", os.path.join(scratch, "loop")], "refuse"),
        Case("run", "poses.file is inside out", ["run", "--quick", "--set", f'poses.file="{os.path.join(scratch, "plan", "grid.toml")}"', "--out", os.path.join(scratch, "plan")], "refuse"),
    ]
    return cases


def predict_cases(scratch):
    out = ["--out", os.path.join(scratch, "out", "pred")]
    flags = [
        (["--map-points", "100000"], "refuse"), (["--map-points", "1"], "refuse"),
        (["--trials", "1000000000"], "refuse"), (["--trials", "0"], "refuse"),
        (["--map-joints", "0,7"], "refuse"), (["--map-joints", "2,2"], "refuse"),
        (["--compensation-residual-mm", "nan"], "refuse"), (["--compensation-residual-mm", "1e300"], "refuse"),
        (["--set", "rig.asset=\"tracker\"", "--set", 'rig.compensation="none"', "--map-points", "5"], "any"),
        (["--set", "poses.count=1", "--set", "identification.splits=[1]", "--map-points", "5"], "refuse"),
        # One sensor identifies 8 parameters: run accepts it, and so does predict.
        (["--set", "rig.sensors=1", "--map-points", "5"], "any"),
        (["--set", "poses.count=7", "--set", "identification.splits=[7]", "--map-points", "5"], "refuse"),
        (["--systematics", "bogus"], "refuse"), (["--map-points", "5"], "ok"),
    ]
    return [Case("predict", " ".join(f), ["predict"] + f + out, e, timeout=120) for f, e in flags]


def misc_cases(scratch):
    B = os.path.join
    cases = []
    for f, e in [(["--poses", "0"], "refuse"), (["--poses", "1000000000"], "refuse"), (["--rtol", "nan"], "refuse"),
                 (["--rtol", "0"], "refuse"), (["--sensors", "0"], "refuse"), (["--sensors", "100"], "refuse"),
                 (["--rig", "/dev/null"], "refuse"), (["--robot", "/nonexistent.toml"], "refuse"),
                 (["--priority", "bogus"], "refuse"), (["--seed", "-1"], "refuse"), (["--poses", "1"], "any")]:
        cases.append(Case("identifiability", " ".join(f), ["identifiability"] + f, e))
    for f, e in [(["-n", "0"], "refuse"), (["-n", "100000000"], "refuse"), (["--candidates", "1000000000"], "refuse"),
                 (["--trials", "1000000000"], "refuse"), (["--random-grids", "1000000000"], "refuse"),
                 (["--full-range", "--set", f'robot.asset="{B(scratch, "urdf", "q2-limit--1e300-1e300.urdf")}"'], "refuse")]:
        cases.append(Case("plan-poses", " ".join(f), ["plan-poses"] + f + ["--out", B(scratch, "out", "pp2")], e))
    for f, e in [(["--trials", "1000000000"], "refuse"), (["--poses", "100000000"], "refuse"), (["--split", "0"], "refuse"),
                 (["--poses", "10", "--split", "20"], "refuse")]:
        cases.append(Case("design-rig", " ".join(f), ["design-rig"] + f + ["--out", B(scratch, "out", "dr2")], e))
    for f, e in [(["--set", "iso9283.cycles=1000000000"], "refuse"), (["--set", "physics.hold_time=1e7"], "refuse")]:
        cases.append(Case("iso9283", " ".join(f), ["iso9283", "--quick"] + f + ["--out", B(scratch, "out", "iso")], e))
    for f, e in [(["--set", "physics.dt=1e-12"], "refuse")]:
        cases.append(Case("characterise", " ".join(f), ["characterise"] + f + ["--out", B(scratch, "out", "ch")], e))
    # CSVs.
    csvs = {
        "header-only.csv": ("t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6\n", "refuse"),
        "nan.csv": ("t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6\n0,nan,0,0,0,0,0,1,1,1,1,1,1\n", "refuse"),
        "huge-angle.csv": ("t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6\n0,1e20,0,0,0,0,0,1,1,1,1,1,1\n", "refuse"),
        "huge-count.csv": ("t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6\n0,0,0,0,0,0,0,1e300,1,1,1,1,1\n", "refuse"),
        "time-backwards.csv": ("t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6\n1,0,0,0,0,0,0,1,1,1,1,1,1\n0,0,0,0,0,0,0,1,1,1,1,1,1\n", "refuse"),
        "ragged.csv": ("t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6\n0,0,0\n", "refuse"),
        "binary.csv": ("\x00\xff" * 100, "refuse"),
        "empty.csv": ("", "refuse"),
        "bom.csv": ("\ufefft_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6\n", "refuse"),
    }
    for name, (text, e) in csvs.items():
        p = B(scratch, name)
        with open(p, "w") as f:
            f.write(text)
        cases.append(Case("import", name, ["import", p, "-o", B(scratch, "out", name + ".mcap")], e))
    cases.append(Case("import", "output is its input", ["import", B(scratch, "in-place.csv"), "-o", B(scratch, "in-place.csv")], "refuse",
                      setup=lambda: shutil.copy(B(scratch, "nan.csv"), B(scratch, "in-place.csv")),
                      after=lambda: _same(B(scratch, "in-place.csv"), B(scratch, "nan.csv"))))
    cases.append(Case("import", "output is a folder", ["import", B(scratch, "nan.csv"), "-o", scratch], "refuse"))
    cases.append(Case("import", "points mm on a tracker rig", ["import", B(scratch, "points-mm.csv"), "--rig", "tracker", "-o", B(scratch, "out", "p.mcap")], "refuse"))
    cases.append(Case("import", "points all zero", ["import", B(scratch, "points-zero.csv"), "--rig", "tracker", "-o", B(scratch, "out", "p0.mcap")], "refuse"))
    # correct.
    for name, text, e in [("targets-nan.csv", "q1,q2,q3,q4,q5,q6\nnan,0,0,0,0,0\n", "refuse"),
                          ("targets-huge.csv", "q1,q2,q3,q4,q5,q6\n1e20,0,0,0,0,0\n", "refuse"),
                          ("targets-empty.csv", "", "refuse"),
                          ("targets-pose-far.csv", "x,y,z,roll,pitch,yaw\n1e6,0,0,0,0,0\n", "any"),
                          ("targets-pose-nan.csv", "x,y,z,roll,pitch,yaw\nnan,0,0,0,0,0\n", "refuse")]:
        with open(B(scratch, name), "w") as f:
            f.write(text)
        cases.append(Case("correct", name, ["correct", B(scratch, name), "--robot", DOGHI, "--nominal", DOGHI, "-o", B(scratch, "out", "c.csv")], e))
    cases.append(Case("correct", "output is its input", ["correct", B(scratch, "t-in-place.csv"), "--robot", DOGHI, "--nominal", DOGHI, "-o", B(scratch, "t-in-place.csv")], "refuse",
                      setup=lambda: shutil.copy(B(scratch, "targets.csv"), B(scratch, "t-in-place.csv")),
                      after=lambda: _same(B(scratch, "t-in-place.csv"), B(scratch, "targets.csv"))))
    for f, e in [(["--max-joint-deg", "nan"], "refuse"), (["--max-tool-mm", "-1"], "refuse"), (["--max-joint-deg", "1e300"], "any")]:
        cases.append(Case("correct", " ".join(f), ["correct", B(scratch, "targets.csv"), "--robot", DOGHI, "--nominal", DOGHI, "-o", B(scratch, "out", "c2.csv")] + f, e))
    # replay of damaged logs.
    logs = {"empty.mcap": b"", "garbage.mcap": b"\x89MCAP0\r\n" + b"\xff" * 1000, "magic-only.mcap": b"\x89MCAP0\r\n",
            "text.mcap": b"hello world\n" * 10}
    for name, data in logs.items():
        p = B(scratch, name)
        with open(p, "wb") as f:
            f.write(data)
        cases.append(Case("replay", name, ["replay", p, "--out", B(scratch, "out", "rp")], "refuse"))
        cases.append(Case("import", "bag " + name, ["import", p, "-o", B(scratch, "out", "bag.mcap")], "refuse"))
    cases.append(Case("replay", "no such log", ["replay", "/nonexistent.mcap"], "refuse"))
    cases.append(Case("replay", "a folder", ["replay", scratch], "refuse"))
    # merge.
    for name, text in [("shard-1e12.json", '{"shards": 1e12}'), ("shard-garbage.json", "{{{"), ("shard-empty.json", "")]:
        d = B(scratch, "merge-" + name)
        os.makedirs(d, exist_ok=True)
        with open(B(d, "shard-1-of-2.json"), "w") as f:
            f.write(text)
        cases.append(Case("merge", name, ["merge", d, "--out", B(scratch, "out", "m")], "refuse"))
    cases.append(Case("merge", "no shards", ["merge", B(scratch, "urdf"), "--out", B(scratch, "out", "m2")], "refuse"))
    return cases


SMALL = ["--set", "poses.count=12", "--set", "targets.count=2", "--set", "identification.splits=[10]",
         "--set", "expect=[]", "--set", "outputs.rrd=false"]


def dead_pid():
    return next(p for p in range(4_000_000, 5_000_000) if not os.path.exists(f"/proc/{p}"))


def no_partial(folder, name):
    return lambda: not any(f.startswith(f".{name}.partial-") for f in os.listdir(folder))


def killed_run(scratch, sig):
    """Starts a run into out/killed-SIG, kills it with `sig` after 2 s: what the next run finds."""
    def setup():
        p = subprocess.Popen([BIN[0], "run", "--out", os.path.join(scratch, "out", "killed-" + sig.name)] + SMALL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=scratch)
        time.sleep(2)
        p.send_signal(sig)
        p.wait()
    return setup


def round3_cases(scratch):
    """Issue 34's round-3 cases: output folders, signals, a full disk, compare, merge."""
    B = os.path.join
    out = B(scratch, "out")
    cases = []
    os.makedirs(B(scratch, "real"), exist_ok=True)
    os.symlink(B(scratch, "real"), B(scratch, "link"))
    os.symlink(B(scratch, "nowhere"), B(scratch, "dangling"))
    cases.append(Case("run", "out is a symlink to a folder (followed)", ["run", "--out", B(scratch, "link")] + SMALL, "ok",
                      timeout=180, after=lambda: os.path.islink(B(scratch, "link")) and os.path.isfile(B(scratch, "real", "report.json"))))
    cases.append(Case("run", "out is a dangling symlink", ["run", "--out", B(scratch, "dangling")] + SMALL, "refuse"))
    stale = B(out, f".stale.partial-{dead_pid()}")
    cases.append(Case("run", "a dead run's .partial beside out", ["run", "--out", B(out, "stale")] + SMALL, "ok", timeout=180,
                      setup=lambda: os.makedirs(B(stale, "half"), exist_ok=True), after=lambda: not os.path.exists(stale)))
    for sig in [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGKILL]:
        cases.append(Case("run", f"the run after one killed by {sig.name}", ["run", "--out", B(out, "killed-" + sig.name)] + SMALL,
                          "ok", timeout=180, setup=killed_run(scratch, sig), after=no_partial(out, "killed-" + sig.name)))
    # Two [compare] rigs of one name: folders of their own.
    cmp_dir = B(out, "cmp")
    cases.append(Case("run", "two [compare] rigs of one name",
                      ["run", "--out", cmp_dir, "--set", 'compare.rigs=[{ asset = "isotropic" }, { asset = "isotropic" }]'] + SMALL,
                      "ok", timeout=240,
                      after=lambda: os.path.isdir(B(cmp_dir, "isotropic")) and os.path.isdir(B(cmp_dir, "isotropic-2"))))
    # A full disk (a 64 KiB tmpfs; root only).
    # One disk per case: two cases on one would see each other's files.
    for command, args in [("import", ["import", B(scratch, "dwells.csv"), "-o"]), ("run", ["run"] + SMALL + ["--out"])]:
        disk = B(scratch, "disk-" + command)
        os.makedirs(disk)
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", disk], stderr=subprocess.DEVNULL).returncode != 0:
            continue
        MOUNTS.append(disk)
        target = B(disk, "log.mcap" if command == "import" else "o")
        cases.append(Case(command, "onto a full disk", args + [target], "refuse", timeout=180,
                          after=lambda disk=disk: os.listdir(disk) == [], says=target))
    # merge: shards that do not add up (made by the setup of the first case).
    parts = B(scratch, "parts")
    for name, edit in [("emptied", lambda d: d.update(trials=[])),
                       ("a trial twice", lambda d: d.update(trials=d["trials"] + d["trials"][:1])),
                       ("unknown config", lambda d: [t.update(config=99) for t in d["trials"][:1]]),
                       ("another shard's copy", None)]:
        d = B(scratch, "merge-" + name.replace(" ", "-"))
        cases.append(Case("merge", name, ["merge", d, "--out", B(out, "m-" + name.replace(" ", "-"))], "refuse",
                          setup=shard_variant(parts, d, edit)))
    cases.append(Case("merge", "consistent shards", ["merge", parts, "--out", B(out, "m-ok")], "ok", setup=shards(scratch, parts)))
    # Predict on one sensor (run accepts it: 8 parameters) and a tracker rig.
    cases.append(Case("predict", "one sensor, one pose", ["predict", "--set", "rig.sensors=1", "--set", "poses.count=1",
                                                          "--set", "identification.splits=[1]", "--map-points", "5", "--out", B(out, "p1")], "refuse"))
    # Stopped by a signal mid-way: no .partial at once, exit 128 + the signal, the earlier out stands.
    for sig in [signal.SIGINT, signal.SIGTERM, signal.SIGHUP]:
        o = B(out, "stopped-" + sig.name)
        os.makedirs(o)
        with open(B(o, "report.json"), "w") as f:
            f.write("earlier\n")
        cases.append(Case("run", f"stopped by {sig.name} mid-way", ["run", "--out", o] + SMALL, "stopped", timeout=180,
                          kill=(sig, 0.5), after=lambda o=o: no_partial(out, os.path.basename(o))()
                          and os.listdir(o) == ["report.json"] and open(B(o, "report.json")).read() == "earlier\n"))
    # replay --set of what the log cannot change: refused by key.
    log = B(scratch, "dwells.mcap")
    for key in ["rig.asset=portal", "rig.sensors=3", "robot.asset=ur5e", "rig.compensation=bench", "physics.dt=0.002",
                "poses.count=5", "seed=7", "truth.translation_mm=1", "sweep.trials=3", "targets.count=4",
                "iso9283.cycles=2", "outputs.mcap=false", "registration.points=3", "compare.rigs=[]"]:
        cases.append(Case("replay", f"--set {key}", ["replay", log, "--set", key, "--out", B(out, "rs")], "refuse",
                          setup=imported(scratch), says=f"cannot honour `{key.split('=')[0]}`"))
    return cases


IMPORT = threading.Lock()


def imported(scratch):
    """Imports dwells.csv as dwells.mcap once (the replay cases' log)."""
    def setup():
        with IMPORT:
            log = os.path.join(scratch, "dwells.mcap")
            if not os.path.isfile(log):
                subprocess.run([BIN[0], "import", os.path.join(scratch, "dwells.csv"), "--robot", "doghi", "--rig", "isotropic",
                                "-o", log], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=scratch, check=True)
    return setup


SHARDS = threading.Lock()


def shards(scratch, parts):
    def setup():
        with SHARDS:
            make_shards(scratch, parts)
    return setup


def make_shards(scratch, parts):
        if os.path.isfile(os.path.join(parts, "shard-2-of-2.json")):
            return
        os.makedirs(parts, exist_ok=True)
        for k in ["1/2", "2/2"]:
            subprocess.run([BIN[0], "run", os.path.join(ROOT, "scenarios", "figure10.toml"), "--quick", "--shard", k,
                            "--out", parts, "--set", "sweep.quick_trials=1",
                            "--set", 'sweep.configs=[{ asset = "portal", sensors = 3 }, { asset = "isotropic" }]',
                            "--set", "poses.count=30", "--set", "identification.splits=[30]", "--set", "expect=[]"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=scratch, check=True)


def shard_variant(parts, d, edit):
    import json

    def setup():
        shards(os.path.dirname(parts), parts)()
        os.makedirs(d, exist_ok=True)
        for k in [1, 2]:
            with open(os.path.join(parts, f"shard-{k}-of-2.json")) as f:
                data = json.load(f)
            if edit is None and k == 2:
                # Shard 1's file copied in as shard 2.
                with open(os.path.join(parts, "shard-1-of-2.json")) as f:
                    data = json.load(f)
            elif edit is not None and k == 1:
                edit(data)
            with open(os.path.join(d, f"shard-{k}-of-2.json"), "w") as f:
                json.dump(data, f)
    return setup


BIN = []
MOUNTS = []


def _same(a, b):
    with open(a, "rb") as x, open(b, "rb") as y:
        return x.read() == y.read()


def prepare(scratch):
    # 200 dwells of 30 samples: a log larger than the full-disk cases' 64 KiB.
    with open(os.path.join(scratch, "dwells.csv"), "w") as f:
        f.write("t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,c1,c2,c3,c4,c5,c6\n")
        for k in range(6000):
            p, m = divmod(k, 30)
            q = p % 40 + min(m, 15) / 15
            f.write(f"{k * 0.01:.2f},{q:.4f},{-q / 2:.4f},0,0,0,0,{int(100 * q)},{int(-50 * q)},{int(20 * q)},{int(30 * q)},{int(-10 * q)},{int(5 * q)}\n")
    os.makedirs(os.path.join(scratch, "urdf"))
    os.makedirs(os.path.join(scratch, "out"))
    os.makedirs(os.path.join(scratch, "plan"))
    with open(os.path.join(scratch, "plan", "grid.toml"), "w") as f:
        f.write("# grid\n")
    with open(os.path.join(scratch, "targets.csv"), "w") as f:
        f.write("q1,q2,q3,q4,q5,q6\n0.1,-0.3,0.4,0.2,0.5,0.1\n")
    os.symlink("loop", os.path.join(scratch, "loop"))
    header = "t_s,pose,x_mm,y_mm,z_mm\n"
    with open(os.path.join(scratch, "points-mm.csv"), "w") as f:
        f.write(header + "".join(f"{i},{i},{1000 + i},{200 * i},{500}\n" for i in range(20)))
    with open(os.path.join(scratch, "points-zero.csv"), "w") as f:
        f.write(header + "".join(f"{i},{i},0,0,0\n" for i in range(20)))


def classify(case, code, err, timed_out, signalled, after_ok):
    if timed_out:
        return "HANG"
    if signalled:
        return "ABORT"
    if code == 101 or "panicked" in err:
        return "PANIC"
    if after_ok is False:
        return "LOST"
    if case.kill:
        return "stopped" if code == 128 + case.kill[0] else "UNCLEAR"
    if case.says and code != 0 and case.says not in err:
        return "UNCLEAR"
    if code == 0:
        return "SILENT" if case.expect == "refuse" else "ok"
    # wirecal's own errors say "wirecal:"; clap's usage errors "error:".
    refused = 1 <= code <= 6 and ("wirecal" in err or "error:" in err)
    if not refused:
        return "UNCLEAR"
    return "WRONG" if case.expect == "ok" else "refused"


def run_one(binary, case, scratch):
    if case.setup:
        case.setup()
    start = time.time()
    p = subprocess.Popen([binary] + case.args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         cwd=scratch, start_new_session=True)
    timed_out = False
    if case.kill:
        sig, wait = case.kill
        o = case.args[case.args.index("--out") + 1]
        while not any(f.startswith(f".{os.path.basename(o)}.partial-") for f in os.listdir(os.path.dirname(o))):
            if p.poll() is not None or time.time() - start > case.timeout:
                break
            time.sleep(0.02)
        time.sleep(wait)
        p.send_signal(sig)
    try:
        _, err = p.communicate(timeout=case.timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        _, err = p.communicate()
        timed_out = True
    err = err.decode(errors="replace")
    after_ok = case.after() if case.after else None
    outcome = classify(case, p.returncode, err, timed_out, p.returncode < 0, after_ok)
    last = err.strip().splitlines()[-1] if err.strip() else ""
    return case, outcome, p.returncode, time.time() - start, last


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "debug", "wirecal"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", default="")
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args()
    scratch = tempfile.mkdtemp(prefix="wirecal-probe-")
    prepare(scratch)
    BIN.append(os.path.abspath(a.bin))
    cases = urdf_cases(scratch) + run_cases(scratch) + predict_cases(scratch) + misc_cases(scratch) + round3_cases(scratch)
    cases = [c for c in cases if a.only in c.command + " " + c.name]
    table = collections.defaultdict(collections.Counter)
    bad = 0
    # In-place and setup cases run alone (they share files).
    with concurrent.futures.ThreadPoolExecutor(a.jobs) as pool:
        for case, outcome, code, secs, last in pool.map(lambda c: run_one(a.bin, c, scratch), cases):
            table[case.command][outcome] += 1
            expected = outcome in ("ok", "refused", "stopped") or (outcome in ("UNCLEAR", "WRONG") and case.expect == "any")
            if not expected or a.verbose:
                print(f"{outcome:8} {case.command:16} {case.name}: exit {code}, {secs:.1f} s: {last[:200]}")
            bad += outcome in ("PANIC", "ABORT", "HANG", "SILENT", "LOST")
    outcomes = sorted({o for c in table.values() for o in c})
    print(f"\n{'command':16} {'cases':>5} " + " ".join(f"{o:>8}" for o in outcomes))
    for cmd, c in sorted(table.items()):
        print(f"{cmd:16} {sum(c.values()):5} " + " ".join(f"{c[o]:8}" for o in outcomes))
    print(f"{'all':16} {sum(sum(c.values()) for c in table.values()):5}")
    for m in MOUNTS:
        subprocess.run(["umount", m])
    shutil.rmtree(scratch, ignore_errors=True)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
