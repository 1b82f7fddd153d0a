#!/usr/bin/env python3
"""Cross-check relume's Haar transform (formats::haar, via wavelet-encode) against PyWavelets.

Writes a random cube:R transport-like matrix, encodes it with `wavelet-encode --threshold 0`
(every non-zero coefficient kept, so the CSR holds the full transform), and compares each row
with `pywt.wavedec2(face, 'haar')` after reordering pywt's output into relume's `haar:R`
order: per face, index 0 = cA; the level with an s×s detail grid at [s², 4s²), kind k at
k·s² + i·s + j with k=1 ← cV ('ad', left−right), k=2 ← cH ('da', top−bottom), k=3 ← cD.

Also times both: wavelet-encode end to end (read .npy, transform, select, write .npz; its
sidecar's `rows_per_second`) against pywt.wavedec2 on all faces at once (one batched call,
pywt's fastest path; transform only). Appends one CSV row to bench/results/wavelet_pywt.csv.

Needs: pip install numpy scipy PyWavelets
"""
import argparse, csv, json, os, platform, subprocess, sys, tempfile, time
import numpy as np
import pywt
import scipy.sparse


def pywt_to_relume(face_coeffs, r):
    """pywt.wavedec2 output of one R×R face → relume's linear haar order (R² values)."""
    out = np.empty(r * r, dtype=np.float64)
    out[0] = face_coeffs[0][0, 0]
    for cH, cV, cD in face_coeffs[1:]:  # coarsest level first
        s = cH.shape[0]
        for k, block in ((1, cV), (2, cH), (3, cD)):
            out[k * s * s:(k + 1) * s * s] = block.reshape(-1)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="target/release/wavelet-encode")
    ap.add_argument("--resolution", type=int, default=64)
    ap.add_argument("--rows", type=int, default=512)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--csv", default="bench/results/wavelet_pywt.csv")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    r, n = a.resolution, a.rows
    levels = int(np.log2(r))
    rng = np.random.default_rng(a.seed)
    # Smooth plus noise plus a few spikes: values of every scale.
    t = (1.0 + rng.random((n, 6 * r * r)) * 0.1).astype(np.float32)
    t[:, rng.integers(0, 6 * r * r, 50)] += 10.0

    with tempfile.TemporaryDirectory() as tmp:
        inp, out = os.path.join(tmp, "T.npy"), os.path.join(tmp, "T.npz")
        np.save(inp, t)
        side = {"kind": "transport", "basis": {"kind": "cube", "resolution": r}, "rows": None, "channels": 1,
                "albedo_applied": True, "scene": None, "shape": [n, 6 * r * r], "parameters": {},
                "statistics": {}, "command": ["pywt_crosscheck.py"], "created_by": "pywt_crosscheck.py"}
        with open(inp + ".json", "w") as f:
            json.dump(side, f)
        start = time.perf_counter()
        subprocess.run([a.bin, inp, "--threshold", "0", "--threads", str(a.threads), "--quiet", "-o", out], check=True)
        wall = time.perf_counter() - start
        relume = scipy.sparse.load_npz(out).toarray().astype(np.float64)
        with open(out + ".json") as f:
            stats = json.load(f)["statistics"]

    # pywt, batched over all faces of all rows (float64, its native precision).
    faces = t.astype(np.float64).reshape(n * 6, r, r)
    start = time.perf_counter()
    batched = pywt.wavedec2(faces, "haar", level=levels, axes=(-2, -1))
    pywt_seconds = time.perf_counter() - start

    worst = 0.0
    for f in range(n * 6):
        per_face = [batched[0][f]] + [tuple(b[f] for b in level) for level in batched[1:]]
        expected = pywt_to_relume(per_face, r)
        row, face = divmod(f, 6)
        got = relume[row, face * r * r:(face + 1) * r * r]
        worst = max(worst, np.max(np.abs(got - expected)) / np.max(np.abs(expected)))
    ok = worst <= 1e-5

    relume_rps = stats["rows_per_second"]
    pywt_rps = n / pywt_seconds
    row = {
        "date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(), "cpus": os.cpu_count(),
        "threads": a.threads, "resolution": r, "rows": n, "max_rel_diff": f"{worst:.3e}", "match_1e-5": ok,
        "relume_rows_per_s": f"{relume_rps:.0f}", "relume_wall_s_incl_startup": f"{wall:.3f}",
        "pywt_rows_per_s": f"{pywt_rps:.0f}", "ratio_relume_over_pywt": f"{relume_rps / pywt_rps:.2f}",
        "pywt_version": pywt.__version__,
    }
    os.makedirs(os.path.dirname(a.csv), exist_ok=True)
    new = not os.path.exists(a.csv)
    with open(a.csv, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(row))
        if new:
            w.writeheader()
        w.writerow(row)
    print(", ".join(f"{k}={v}" for k, v in row.items()))
    print("relume rows/s: read .npy + transform + select + write .npz; pywt rows/s: transform only, batched")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
