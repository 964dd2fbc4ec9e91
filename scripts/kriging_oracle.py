#!/usr/bin/env python3
"""Independent answers for repose's dual kriging: scipy's RBFInterpolator (degree=1, no smoothing)
on seeded control points of two rigidly moving segments. Writes tests/data/kriging_golden.json,
which `cargo test` compares against (tests/smoothing.rs). Run: python3 scripts/kriging_oracle.py"""
import json
import pathlib

import numpy as np
from scipy.interpolate import RBFInterpolator
from scipy.spatial.transform import Rotation

rng = np.random.default_rng(20261213)
# Two "bones" along z (thigh above, shank below a knee at the origin), 60 control points each.
thigh = rng.uniform([-40, -40, 20], [40, 40, 200], size=(60, 3))
shank = rng.uniform([-40, -40, -200], [40, 40, -20], size=(60, 3))
control = np.vstack([thigh, shank])
segment = [0] * 60 + [1] * 60
# Posture: the thigh turns 5 deg about x and shifts; the shank flexes 40 deg about the y axis
# through (0, 0, 0) after the thigh's motion.
t_thigh = np.eye(4)
t_thigh[:3, :3] = Rotation.from_euler("x", 5, degrees=True).as_matrix()
t_thigh[:3, 3] = [1.5, -2.0, 0.5]
t_knee = np.eye(4)
t_knee[:3, :3] = Rotation.from_euler("y", 40, degrees=True).as_matrix()
t_shank = t_thigh @ t_knee
transforms = [t_thigh, t_shank]


def apply(t, p):
    return p @ t[:3, :3].T + t[:3, 3]


posed = np.vstack([apply(t_thigh, thigh), apply(t_shank, shank)])
queries = rng.uniform([-45, -45, -40], [45, 45, 40], size=(40, 3))
out = {
    "source": "scipy.interpolate.RBFInterpolator(degree=1, smoothing=0), scipy "
    + __import__("scipy").__version__,
    "control_points": control.tolist(),
    "control_segments": segment,
    "transforms": [t[:3, :].tolist() for t in transforms],
    "queries": queries.tolist(),
}
for kernel in ["linear", "cubic"]:
    rbf = RBFInterpolator(control, posed - control, kernel=kernel, degree=1)
    out[f"posed_{kernel}"] = (queries + rbf(queries)).tolist()
path = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "kriging_golden.json"
path.write_text(json.dumps(out, indent=1) + "\n")
print(f"wrote {path}")
