#!/usr/bin/env python3
"""Synthetic transport-like matrices, with sidecars, for bench/cpca until raytrace-transport
produces the default scene's (same shapes: 6064 vertex rows; SH order 10 = 100 columns,
cube:16 = 1536 columns).

Each row is the clamped-cosine transport of a vertex, max(0, n·ω)·V(ω), with V a smooth random
visibility, sampled at cube:16 texel directions (times the texel solid angle); the SH version
projects that row onto real SH up to order 10. Nearby normals give similar rows, the local
coherence CPCA exploits.

    python3 bench/cpca/synthetic.py OUT_DIR [--rows 6064] [--seed 0]
"""
import argparse, json, os
import numpy as np
from scipy.special import sph_harm_y


def cube_directions(res):
    """Unit directions and exact-enough solid angles of cube:res texels (faces +X,-X,+Y,-Y,+Z,-Z)."""
    t = (np.arange(res) + 0.5) / res * 2 - 1
    s, tt = np.meshgrid(t, t)  # rows = t, columns = s
    faces = [
        (np.ones_like(s), -tt, -s), (-np.ones_like(s), -tt, s),
        (s, np.ones_like(s), tt), (s, -np.ones_like(s), -tt),
        (s, -tt, np.ones_like(s)), (-s, -tt, -np.ones_like(s)),
    ]
    d = np.concatenate([np.stack(f, -1).reshape(-1, 3) for f in faces])
    r2 = (d ** 2).sum(1)
    omega = (2.0 / res) ** 2 / r2 ** 1.5  # differential solid angle at the texel centre
    return d / np.sqrt(r2)[:, None], omega


def real_sh(order, dirs):
    theta = np.arccos(np.clip(dirs[:, 1], -1, 1))  # polar angle from +Y
    phi = np.arctan2(dirs[:, 0], -dirs[:, 2])
    cols = []
    for l in range(order):
        for m in range(-l, l + 1):
            y = sph_harm_y(l, abs(m), theta, phi)
            if m > 0:
                cols.append(np.sqrt(2) * (-1) ** m * y.real)
            elif m < 0:
                cols.append(np.sqrt(2) * (-1) ** m * y.imag)
            else:
                cols.append(y.real)
    return np.stack(cols, 1)


def sidecar(path, basis, rows, cols, seed):
    sc = {"kind": "transport", "basis": basis, "rows": {"kind": "vertices", "count": rows},
          "channels": 1, "albedo_applied": False, "scene": None, "shape": [rows, cols],
          "parameters": {"synthetic": True, "seed": seed}, "statistics": {},
          "command": ["bench/cpca/synthetic.py"], "created_by": "bench/cpca/synthetic.py"}
    with open(path + ".json", "w") as f:
        json.dump(sc, f, indent=1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--rows", type=int, default=6064)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    os.makedirs(a.out, exist_ok=True)
    dirs, omega = cube_directions(16)
    n = rng.normal(size=(a.rows, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # Smooth visibility: a few random occluding caps per vertex, fading with the normal.
    caps = rng.normal(size=(8, 3)); caps /= np.linalg.norm(caps, axis=1, keepdims=True)
    shade = rng.uniform(0, 1, size=(a.rows, 8)) * (n @ caps.T > 0)
    vis = np.clip(1 - shade @ (np.maximum(0, caps @ dirs.T) ** 4), 0, 1)
    cube = (np.maximum(0, n @ dirs.T) * vis * omega / np.pi).astype(np.float32)
    p = os.path.join(a.out, "T_cube16_vertices.npy"); np.save(p, cube)
    sidecar(p, {"kind": "cube", "resolution": 16}, a.rows, cube.shape[1], a.seed)
    sh = (cube.astype(np.float64) @ real_sh(10, dirs)).astype(np.float32)
    p = os.path.join(a.out, "T_sh10_vertices.npy"); np.save(p, sh)
    sidecar(p, {"kind": "sh", "order": 10}, a.rows, sh.shape[1], a.seed)
    print(f"wrote {a.out}/T_cube16_vertices.npy {cube.shape} and T_sh10_vertices.npy {sh.shape}")


if __name__ == "__main__":
    main()
