#!/usr/bin/env python3
"""An independent check of docs/real-data.md's figures: the FANUC R-2000iC
laser-tracker set calibrated with numpy and scipy, not with wirecal's code.

Run by hand (it is not part of CI: the data has no licence to copy):

    python3 tools/fanuc_check.py N1N2N3Jval.csv r2000ic165f.urdf [every]

It reads the data's own file (three SMRs in mm, six zero columns, the
controller's joints in degrees, FANUC's J3 from the horizontal: q3 = J2 + J3)
and the URDF's six revolute joints (their origins and axes; the tip is
link_6), holds out every `every`-th pose (default 4, as `identification.control
= { every = 4 }`), and fits on the others:

- before: the nominal robot, with the tracker's pose (6) and the three
  reflectors in the flange frame (9) fitted;
- after: the same, with every joint frame free in all six directions (a
  redundant model, 36 more parameters; least squares does not mind, and any
  complete robot model reaches the same minimum).

Residuals are weighted along and across the tracker's beam by the Leica AT500
figures wirecal's tracker rig defaults to (sigma = 5 um + 0.15 um/m along,
7.5 um + 3 urad x range across), as wirecal weights them; the figures printed
are the unweighted RMS of the x y z residuals (E_T), calibration and control.
"""

import sys
import xml.etree.ElementTree as ET

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation as Rot


def chain(urdf):
    """The revolute joints from the root to link_6: (origin xyz, rpy, axis)."""
    joints = {j.find("child").get("link"): j for j in ET.parse(urdf).getroot().iter("joint")}
    out, link = [], "link_6"
    while link in joints:
        j = joints[link]
        o = j.find("origin")
        xyz = np.array([float(v) for v in o.get("xyz", "0 0 0").split()])
        rpy = np.array([float(v) for v in o.get("rpy", "0 0 0").split()])
        axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
        if j.get("type") == "revolute":
            out.append((xyz, rpy, axis))
        else:
            raise SystemExit(f"joint {j.get('name')} on the chain is {j.get('type')}")
        link = j.find("parent").get("link")
    return out[::-1]


def frame(xyz, rotvec):
    t = np.eye(4)
    t[:3, :3] = Rot.from_rotvec(rotvec).as_matrix()
    t[:3, 3] = xyz
    return t


def fk(joints, q, errors):
    """The flange (link_6) frame: each origin, then its error, then the joint."""
    t = np.eye(4)
    for (xyz, rpy, axis), qj, e in zip(joints, q, errors):
        o = np.eye(4)
        o[:3, :3] = Rot.from_euler("xyz", rpy).as_matrix()
        o[:3, 3] = xyz
        t = t @ o @ frame(e[:3], e[3:]) @ frame(np.zeros(3), axis * qj)
    return t


def weights(p):
    """sigma_ref * Sigma^(-1/2) for a point p in the tracker frame (m)."""
    d = np.linalg.norm(p)
    a, c = 5e-6 + 0.15e-6 * d, 7.5e-6 + 3e-6 * d
    u = p / d
    uu = np.outer(u, u)
    return uu / a + (np.eye(3) - uu) / c


def residuals(x, joints, qs, pts, robot_free):
    tr = frame(x[3:6], x[:3])
    inv = np.linalg.inv(tr)
    g = x[6:15].reshape(3, 3)
    errors = x[15:].reshape(6, 6) if robot_free else np.zeros((6, 6))
    out = []
    for q, p in zip(qs, pts):
        f = fk(joints, q, errors)
        for b in range(3):
            y = inv[:3, :3] @ (f[:3, :3] @ g[b] + f[:3, 3]) + inv[:3, 3]
            out.append(y - p[b])
    return np.array(out)


def fit(x0, joints, qs, pts, robot_free):
    def weighted(x):
        e = residuals(x, joints, qs, pts, robot_free)
        return np.concatenate([weights(p) @ r for p, r in zip(pts.reshape(-1, 3), e)])

    return least_squares(weighted, x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200000).x


def rms(e):
    return float(np.sqrt(np.mean(np.square(e))))


def main():
    data, urdf = sys.argv[1], sys.argv[2]
    every = int(sys.argv[3]) if len(sys.argv) > 3 else 4
    d = np.loadtxt(data)
    pts = d[:, :9].reshape(-1, 3, 3) / 1000.0
    j = np.radians(d[:, 15:21])
    qs = j.copy()
    qs[:, 2] = j[:, 2] + j[:, 1]
    joints = chain(urdf)
    held = np.array([(k + 1) % every == 0 for k in range(len(qs))])
    cal, ctl = ~held, held
    # The frames from several starts, the best kept: a rough placement is
    # not needed, and no number of wirecal's goes in.
    best = None
    for seed in range(12):
        rng = np.random.default_rng(seed)
        x0 = np.concatenate([rng.normal(size=3) * 2, rng.normal(size=3) * 2, rng.normal(size=9) * 0.2])
        x = fit(x0, joints, qs[cal], pts[cal], False)
        c = np.sum(residuals(x, joints, qs[cal], pts[cal], False) ** 2)
        if best is None or c < best[0]:
            best = (c, x)
    frames = best[1]
    after = fit(np.concatenate([frames, np.zeros(36)]), joints, qs[cal], pts[cal], True)
    for name, x, free in [("before, frames fitted", frames, False), ("after", after, True)]:
        a = rms(residuals(x, joints, qs[cal], pts[cal], free))
        b = rms(residuals(x, joints, qs[ctl], pts[ctl], free))
        print(f"{name}: E_T calibration {a * 1e3:.4f} mm ({cal.sum()} poses), control {b * 1e3:.4f} mm ({ctl.sum()} poses)")


if __name__ == "__main__":
    main()
