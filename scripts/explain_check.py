#!/usr/bin/env python3
"""Check `repose explain` output against scipy: the region's soft-tissue nodes posed by an
independent dual-kriging solve (RBFInterpolator, degree=1, no smoothing) of the control points'
displacements. Prints the largest difference; exits 1 when it exceeds the tolerance (1e-6 mm).
Usage: scripts/explain_check.py region.json [more.json ...]"""
import json
import sys

import numpy as np
from scipy.interpolate import RBFInterpolator

worst_all = 0.0
for path in sys.argv[1:]:
    r = json.load(open(path))
    if r["nugget"] != 0:
        sys.exit(f"{path}: nugget {r['nugget']}: scipy's smoothing has another sign convention")
    ctrl = np.array(r["control_points"])
    disp = np.array(r["control_points_posed"]) - ctrl
    nodes = np.array(r["node_positions"])
    rbf = RBFInterpolator(ctrl, disp, kernel=r["kernel"], degree=1)
    posed = nodes + rbf(nodes)
    worst = float(np.abs(posed - np.array(r["node_positions_posed"])).max()) if len(nodes) else 0.0
    worst_all = max(worst_all, worst)
    print(f"{path}: {r['joint']} {r['posture']}: {len(ctrl)} control points, {len(nodes)} nodes, "
          f"largest difference from scipy {worst:.2e} mm")
sys.exit(0 if worst_all <= 1e-6 else 1)
