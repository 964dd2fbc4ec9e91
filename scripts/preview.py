#!/usr/bin/env python3
"""Flat-shaded orthographic preview of an FE-glTF file (front and side views) as a PNG, for looking
at a model or a pose without a viewer (numpy and Pillow).
Usage: scripts/preview.py FILE.glb OUT.png [xray]   (xray leaves the skin out)"""
import json, struct, sys
import numpy as np
from PIL import Image

b = open(sys.argv[1], 'rb').read()
jl = struct.unpack('<I', b[12:16])[0]
j = json.loads(b[20:20 + jl])
bin0 = 20 + jl + 8
def view(acc_i):
    a = j['accessors'][acc_i]; bv = j['bufferViews'][a['bufferView']]
    off = bin0 + bv.get('byteOffset', 0) + a.get('byteOffset', 0)
    n = a['count']; comp = {'SCALAR': 1, 'VEC3': 3}[a['type']]
    dt = {5126: np.float32, 5125: np.uint32}[a['componentType']]
    return np.frombuffer(b, dtype=dt, count=n * comp, offset=off).reshape(n, comp) if comp > 1 else np.frombuffer(b, dtype=dt, count=n, offset=off)
pos = view(0).astype(np.float64)
colors = {'bone': (230, 220, 190), 'flesh': (170, 85, 70), 'skin': (225, 190, 160), 'ligament': (200, 220, 250), 'other': (150, 150, 150)}
mat_kind = [m['name'] for m in j.get('materials', [])]
tris, cols = [], []
for mesh in j['meshes']:
    for p in mesh['primitives']:
        if p.get('mode', 4) != 4: continue
        idx = view(p['indices']).reshape(-1, 3)
        kind = mat_kind[p['material']] if 'material' in p else 'other'
        if kind == 'skin' and len(sys.argv) > 3 and sys.argv[3] == 'xray': continue
        tris.append(idx); cols.append(np.tile(colors.get(kind, (150,150,150)), (len(idx), 1)))
tris = np.vstack(tris); cols = np.vstack(cols).astype(float)
W = 500
def render(axes, depth_axis, sign):
    p = pos[:, axes]; lo = pos.min(0); hi = pos.max(0)
    span = max(hi[axes[0]] - lo[axes[0]], hi[axes[1]] - lo[axes[1]])
    s = (W - 20) / span
    img = np.full((W, W, 3), 255.0); zb = np.full((W, W), -np.inf)
    v = pos[tris]  # T,3,3
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]); nn = np.linalg.norm(n, axis=1) + 1e-12
    shade = np.abs(n[:, depth_axis] / nn) * 0.8 + 0.2
    X = (v[:, :, axes[0]] - lo[axes[0]]) * s + 10
    Y = W - 10 - (v[:, :, axes[1]] - lo[axes[1]]) * s
    Z = sign * v[:, :, depth_axis]
    for t in range(len(tris)):
        x, y, z = X[t], Y[t], Z[t]
        x0, x1 = int(max(min(x), 0)), int(min(max(x), W - 1)); y0, y1 = int(max(min(y), 0)), int(min(max(y), W - 1))
        if x1 < x0 or y1 < y0: continue
        gx, gy = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        d = (y[1] - y[2]) * (x[0] - x[2]) + (x[2] - x[1]) * (y[0] - y[2])
        if abs(d) < 1e-12: continue
        l0 = ((y[1] - y[2]) * (gx - x[2]) + (x[2] - x[1]) * (gy - y[2])) / d
        l1 = ((y[2] - y[0]) * (gx - x[2]) + (x[0] - x[2]) * (gy - y[2])) / d
        l2 = 1 - l0 - l1
        m = (l0 >= 0) & (l1 >= 0) & (l2 >= 0)
        if not m.any(): continue
        zz = l0 * z[0] + l1 * z[1] + l2 * z[2]
        sub = zb[y0:y1 + 1, x0:x1 + 1]
        upd = m & (zz > sub)
        sub[upd] = zz[upd]
        img[y0:y1 + 1, x0:x1 + 1][upd] = cols[t] * shade[t]
    return img
front = render([1, 2], 0, 1.0)   # looking from +X (front): horizontal Y, vertical Z
side = render([0, 2], 1, -1.0)   # looking from -Y (right side): horizontal X
Image.fromarray(np.hstack([front, side]).astype(np.uint8)).save(sys.argv[2])
print('wrote', sys.argv[2], len(tris), 'triangles')
