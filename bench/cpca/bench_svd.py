#!/usr/bin/env python3
"""`pca-fit --mode svd` versus numpy/LAPACK (`np.linalg.svd(full_matrices=False)`, gesdd) on
the same matrices and ranks: the same reconstruction error (numpy's from its singular values,
pca-fit's measured on its stored float32 model) and the time ratio. numpy runs on the
float32 matrix (sgesdd) and on its float64 copy (dgesdd, the precision pca-fit computes in);
pca-fit's time is its report's seconds.fit (SVD + coefficients, no file I/O). threadpoolctl
limits LAPACK/BLAS to --threads, `pca-fit --threads` likewise. Every timing is repeated
--repeat times; the CSV keeps each, the summary gives the median and the spread (min–max).

    python3 bench/cpca/bench_svd.py IN.npy... [--pca-fit target/release/pca-fit]
        [--rank 1 4 16] [--repeat 3] [--threads 1 2] [--csv bench/results/cpca_svd.csv]
"""
import argparse, csv, os, sys, tempfile, time
import numpy as np
from threadpoolctl import threadpool_limits
from common import machine, run_tool, load_json


def times(f, repeat):
    out, ts = None, []
    for _ in range(repeat):
        t = time.perf_counter(); out = f(); ts.append(time.perf_counter() - t)
    return np.array(ts), out


def spread(ts):
    return f"{np.median(ts):7.3f} [{ts.min():.3f}–{ts.max():.3f}]"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("inputs", nargs="+")
    ap.add_argument("--pca-fit", dest="pcafit", default="target/release/pca-fit")
    ap.add_argument("--rank", type=int, nargs="+", default=[1, 4, 16])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--csv", default="bench/results/cpca_svd.csv")
    a = ap.parse_args()
    os.makedirs(os.path.dirname(a.csv) or ".", exist_ok=True)
    rows, summary = [], []
    host = machine()
    print(f"{host}, load average at start {os.getloadavg()[0]:.2f}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for inp in a.inputs:
            x = np.load(inp)
            x64 = x.astype(np.float64)
            norm2 = float((x64 ** 2).sum())
            for threads in a.threads:
                with threadpool_limits(threads):
                    t32, (_, s32, _) = times(lambda: np.linalg.svd(x, full_matrices=False), a.repeat)
                    t64, (_, s64, _) = times(lambda: np.linalg.svd(x64, full_matrices=False), a.repeat)
                for r in a.rank:
                    out = os.path.join(tmp, "model.npz")
                    fits = []
                    for _ in range(a.repeat):
                        run_tool([a.pcafit, inp, "--mode", "svd", "--rank", str(r), "--threads", str(threads),
                                  "--quiet", "-o", out])
                        fits.append(load_json(os.path.join(tmp, "model.report.json")))
                    tp = np.array([f["seconds"]["fit"] for f in fits])
                    tail64 = float((s64[r:] ** 2).sum()) / norm2
                    err = fits[0]["relative_squared_error"]
                    for q in range(a.repeat):
                        rows.append(dict(machine=host, load_avg_1min=round(os.getloadavg()[0], 2),
                                         input=os.path.basename(inp), rows=x.shape[0], cols=x.shape[1],
                                         rank=r, threads=threads, repetition=q, numpy_f32_s=t32[q],
                                         numpy_f64_s=t64[q], pcafit_s=tp[q],
                                         numpy_relative_sq_error=tail64,
                                         numpy_f32_relative_sq_error=float((s32[r:].astype(np.float64) ** 2).sum()) / norm2,
                                         pcafit_relative_sq_error=err))
                    line = (f"{os.path.basename(inp):24} R={r:<3} thr={threads} error pca-fit/numpy-f64 "
                            f"{err / max(tail64, 1e-300):.6f}; s: pca-fit {spread(tp)}, numpy f32 {spread(t32)}, "
                            f"f64 {spread(t64)}; time pca-fit/numpy-f32 {np.median(tp) / np.median(t32):.2f}, "
                            f"/numpy-f64 {np.median(tp) / np.median(t64):.2f}")
                    summary.append(line)
                    print(line, flush=True)
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader(); w.writerows(rows)
    print("\nsummary (median [min–max] of the repetitions):")
    print("\n".join(summary))
    print(f"wrote {a.csv}")


if __name__ == "__main__":
    sys.exit(main())
