#!/usr/bin/env python3
"""Compare repose's Verdict metrics with VTK's vtkMeshQuality on seeded random elements.

    pip install vtk
    python3 scripts/verdict_oracle.py                 # compare, print the max discrepancy per metric
    python3 scripts/verdict_oracle.py --write-golden  # also write tests/data/verdict_golden.json

Elements are perturbed ideal shapes (random jitter, rotation, scale and offset), written in LS-DYNA
node order; the wedge goes to VTK as n2 n1 n5 n3 n4 n6 (repose's PENTA6_TO_VTK_WEDGE). repose's values
come from `cargo run --release --example quality_json`.
"""
import json
import math
import os
import subprocess
import sys

import numpy as np
import vtk

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GOLDEN = os.path.join(ROOT, "tests", "data", "verdict_golden.json")
Q = vtk.vtkMeshQuality
PENTA6_TO_VTK_WEDGE = [1, 0, 4, 2, 3, 5]

IDEAL = {
    "hex8": [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],
    # LS-DYNA penta: quad n1..n4, n5 above edge n1-n2, n6 above edge n3-n4.
    "penta6": [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0.5, 0, 0.8), (0.5, 1, 0.8)],
    "tet4": [(0, 0, 0), (1, 0, 0), (0.5, 0.87, 0), (0.5, 0.29, 0.82)],
    "quad4": [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)],
    "tri3": [(0, 0, 0), (1, 0, 0), (0.5, 0.87, 0)],
}
HEX_QUADS = [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
PENTA_QUADS = [[0, 1, 2, 3], [1, 2, 5, 4], [3, 0, 4, 5]]


def cell(cls, pts):
    c = cls()
    for i, p in enumerate(pts):
        c.GetPoints().SetPoint(i, p)
        c.GetPointIds().SetId(i, i)
    return c


def faces(pts, quads):
    cells = [cell(vtk.vtkQuad, [pts[i] for i in q]) for q in quads]
    return min(Q.QuadWarpage(c) for c in cells), max(Q.QuadSkew(c) for c in cells)


def vtk_metrics(kind, pts):
    if kind == "hex8":
        c = cell(vtk.vtkHexahedron, pts)
        w, s = faces(pts, HEX_QUADS)
        return {"scaled_jacobian": Q.HexScaledJacobian(c), "jacobian": Q.HexJacobian(c),
                "verdict_skew": Q.HexSkew(c),
                "verdict_face_warpage": w, "verdict_face_skew": s}
    if kind == "penta6":
        c = cell(vtk.vtkWedge, [pts[i] for i in PENTA6_TO_VTK_WEDGE])
        w, s = faces(pts, PENTA_QUADS)
        return {"scaled_jacobian": Q.WedgeScaledJacobian(c), "jacobian": Q.WedgeJacobian(c),
                "aspect_ratio": Q.WedgeEdgeRatio(c), "verdict_face_warpage": w, "verdict_face_skew": s}
    if kind == "tet4":
        c = cell(vtk.vtkTetra, pts)
        return {"scaled_jacobian": Q.TetScaledJacobian(c), "jacobian": Q.TetJacobian(c),
                "verdict_aspect_ratio": Q.TetAspectRatio(c), "aspect_ratio": Q.TetEdgeRatio(c)}
    if kind == "quad4":
        c = cell(vtk.vtkQuad, pts)
        return {"scaled_jacobian": Q.QuadScaledJacobian(c), "jacobian": Q.QuadJacobian(c),
                "verdict_aspect_ratio": Q.QuadAspectRatio(c), "verdict_skew": Q.QuadSkew(c),
                "verdict_warpage": Q.QuadWarpage(c), "aspect_ratio": Q.QuadEdgeRatio(c)}
    if kind == "tri3":
        c = cell(vtk.vtkTriangle, pts)
        return {"scaled_jacobian": Q.TriangleScaledJacobian(c),
                "verdict_aspect_ratio": Q.TriangleAspectRatio(c), "aspect_ratio": Q.TriangleEdgeRatio(c)}
    raise ValueError(kind)


def rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def elements(seed=20261213, per_kind=24):
    rng = np.random.default_rng(seed)
    out = []
    for kind, ideal in IDEAL.items():
        base = np.array(ideal, dtype=float)
        for k in range(per_kind):
            jitter = 0.0 if k == 0 else (0.05 if k < per_kind // 2 else 0.25)
            pts = base + rng.uniform(-jitter, jitter, size=base.shape)
            if kind in ("quad4", "tri3") and k % 2 == 0:
                pts[:, 2] = 0.0 if kind == "tri3" else pts[:, 2] * 0.0  # planar shells too
            scale = 10 ** rng.uniform(-1, 1)
            pts = pts @ rotation(rng).T * scale + rng.uniform(-100, 100, size=3)
            corners = [[round(float(c), 9) for c in p] for p in pts]
            out.append({"kind": kind, "corners": corners})
    return out


def within(mine, v):
    """The tolerance cargo test uses too: 1e-9 relative, or 1e-12 absolute for values near zero."""
    return mine is not None and (abs(mine - v) <= 1e-9 * abs(v) or abs(mine - v) <= 1e-12)


def repose_metrics(els):
    cmd = ["cargo", "run", "--quiet", "--release", "--example", "quality_json"]
    res = subprocess.run(cmd, cwd=ROOT, input=json.dumps(els), capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def main():
    els = elements()
    for e in els:
        e["vtk"] = vtk_metrics(e["kind"], [tuple(p) for p in e["corners"]])
    ours = repose_metrics(els)
    worst, failed = {}, 0
    for e, r in zip(els, ours):
        for name, v in e["vtk"].items():
            mine = r.get(name)
            diff = math.inf if mine is None else abs(mine - v)
            key = f"{e['kind']}.{name}"
            a, rel = worst.get(key, (0.0, 0.0))
            worst[key] = (max(a, diff), max(rel, diff / abs(v) if v else diff))
            failed += not within(mine, v)
    print(f"VTK {vtk.vtkVersion.GetVTKVersion()}, {len(els)} elements; max discrepancy per metric (abs, rel):")
    for key in sorted(worst):
        print(f"  {key:32s} {worst[key][0]:.3e} {worst[key][1]:.3e}")
    print(f"{failed} values outside the tolerance (1e-9 relative, 1e-12 absolute near zero)")
    if "--write-golden" in sys.argv:
        golden = {"vtk_version": vtk.vtkVersion.GetVTKVersion(),
                  "node_order": "LS-DYNA (penta6 to VTK wedge: n2 n1 n5 n3 n4 n6)",
                  "elements": els}
        with open(GOLDEN, "w") as f:
            json.dump(golden, f, indent=None, separators=(",", ":"))
            f.write("\n")
        print(f"wrote {GOLDEN}")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
