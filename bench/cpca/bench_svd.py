#!/usr/bin/env python3
"""`pca-fit --mode svd` versus numpy/LAPACK (`np.linalg.svd(full_matrices=False)`, gesdd) on
the same matrices and ranks: the same reconstruction error (numpy's from its singular values,
pca-fit's measured on its stored float32 model) and the time ratio. numpy runs on the
float32 matrix (sgesdd) and on its float64 copy (dgesdd, the precision pca-fit computes in);
pca-fit's time is its report's seconds.fit (SVD + coefficients, no file I/O).

    python3 bench/cpca/bench_svd.py --pca-fit target/release/pca-fit IN.npy... \
        [--rank 1 4 16] [--repeat 3] [--threads 2] [--csv bench/results/cpca_svd.csv]
"""
import argparse, csv, os, sys, tempfile, time
import numpy as np
from threadpoolctl import threadpool_limits
from common import machine, run_tool, load_json


def best_time(f, repeat):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter(); out = f(); best = min(best, time.perf_counter() - t)
    return best, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("inputs", nargs="+")
    ap.add_argument("--pca-fit", dest="pcafit", default="target/release/pca-fit")
    ap.add_argument("--rank", type=int, nargs="+", default=[1, 4, 16])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--csv", default="bench/results/cpca_svd.csv")
    a = ap.parse_args()
    os.makedirs(os.path.dirname(a.csv) or ".", exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for inp in a.inputs:
            x = np.load(inp)
            norm2 = float((x.astype(np.float64) ** 2).sum())
            with threadpool_limits(a.threads):
                t32, (_, s32, _) = best_time(lambda: np.linalg.svd(x, full_matrices=False), a.repeat)
                x64 = x.astype(np.float64)
                t64, (_, s64, _) = best_time(lambda: np.linalg.svd(x64, full_matrices=False), a.repeat)
            for r in a.rank:
                out = os.path.join(tmp, "model.npz")
                fits = []
                for _ in range(a.repeat):
                    run_tool([a.pcafit, inp, "--mode", "svd", "--rank", str(r), "--threads", str(a.threads),
                              "--quiet", "-o", out])
                    fits.append(load_json(os.path.join(tmp, "model.report.json")))
                rep = min(fits, key=lambda f: f["seconds"]["fit"])
                tail64 = float((s64[r:] ** 2).sum()) / norm2
                rows.append(dict(machine=machine(), input=os.path.basename(inp), rows=x.shape[0], cols=x.shape[1],
                                 rank=r, threads=a.threads, numpy_f32_s=t32, numpy_f64_s=t64,
                                 pcafit_s=rep["seconds"]["fit"],
                                 numpy_relative_sq_error=tail64,
                                 numpy_f32_relative_sq_error=float((s32[r:].astype(np.float64) ** 2).sum()) / norm2,
                                 pcafit_relative_sq_error=rep["relative_squared_error"]))
                q = rows[-1]
                print(f"{q['input']} R={r}: error pca-fit/numpy {q['pcafit_relative_sq_error'] / max(tail64, 1e-300):.6f}, "
                      f"time pca-fit/numpy-f32 {q['pcafit_s'] / t32:.2f}, pca-fit/numpy-f64 {q['pcafit_s'] / t64:.2f} "
                      f"({q['pcafit_s']:.3f} s vs {t32:.3f} s / {t64:.3f} s)", flush=True)
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader(); w.writerows(rows)
    print(f"wrote {a.csv}")


if __name__ == "__main__":
    sys.exit(main())
