#!/usr/bin/env python3
"""The scipy side of `cargo bench --bench kriging`: the same control points and displacements,
RBFInterpolator(kernel="linear", degree=1), timed; prints the time ratio and the largest difference
from repose's blended positions."""
import json
import sys
import time

import numpy as np
from scipy.interpolate import RBFInterpolator

p = json.load(open(sys.argv[1]))
control, disp, nodes = (np.array(p[k]) for k in ("control", "displacement", "nodes"))
t = time.perf_counter()
posed = nodes + RBFInterpolator(control, disp, kernel="linear", degree=1)(nodes)
scipy_ms = (time.perf_counter() - t) * 1e3
diff = np.abs(posed - np.array(p["posed"])).max()
print(f"scipy RBFInterpolator: {scipy_ms:.1f} ms (one posture) vs repose prepare {p['ours_ms']:.1f} ms "
      f"(all postures): ratio {scipy_ms / p['ours_ms']:.2f}; largest difference {diff:.2e} mm")
