#!/usr/bin/env python3
"""`cluster` versus scikit-learn KMeans(init='k-means++', n_init=1) on the same matrices, K and
seeds (the random streams differ, so inertias are compared as a mean over seeds).

Times: scikit-learn's `fit` against `cluster`'s own compute time (its report's
seconds.cluster: seeding + Lloyd, no file I/O); both on the same thread count (threadpoolctl
limits scikit-learn's OpenMP/BLAS threads). Same tolerance semantics are not possible (see
`cluster --help`); both use tol 1e-4 and at most 300 iterations.

    python3 bench/cpca/bench_cluster.py --cluster target/release/cluster IN.npy... \
        [--k 16 64 256] [--seeds 3] [--threads 2] [--csv bench/results/cpca_cluster.csv]
"""
import argparse, csv, os, sys, tempfile, time
import numpy as np
from sklearn.cluster import KMeans
from threadpoolctl import threadpool_limits
from common import machine, run_tool, load_json


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("inputs", nargs="+")
    ap.add_argument("--cluster", default="target/release/cluster")
    ap.add_argument("--k", type=int, nargs="+", default=[16, 64, 256])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--csv", default="bench/results/cpca_cluster.csv")
    a = ap.parse_args()
    os.makedirs(os.path.dirname(a.csv) or ".", exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for inp in a.inputs:
            x = np.load(inp)
            for k in a.k:
                for seed in range(a.seeds):
                    with threadpool_limits(a.threads):
                        t = time.perf_counter()
                        km = KMeans(n_clusters=k, init="k-means++", n_init=1, random_state=seed,
                                    max_iter=300, tol=1e-4).fit(x)
                        sk_s = time.perf_counter() - t
                    out = os.path.join(tmp, "labels.npy")
                    wall = run_tool([a.cluster, inp, "--k", str(k), "--seed", str(seed),
                                     "--threads", str(a.threads), "--quiet", "-o", out])
                    rep = load_json(os.path.join(tmp, "labels.report.json"))
                    rows.append(dict(machine=machine(), input=os.path.basename(inp), rows=x.shape[0],
                                     cols=x.shape[1], k=k, seed=seed, threads=a.threads,
                                     sklearn_inertia=km.inertia_, cluster_inertia=rep["inertia"],
                                     sklearn_iterations=km.n_iter_, cluster_iterations=rep["iterations"],
                                     sklearn_s=sk_s, cluster_s=rep["seconds"]["cluster"], cluster_wall_s=wall))
                    r = rows[-1]
                    print(f"{r['input']} K={k} seed={seed}: inertia cluster/sklearn "
                          f"{r['cluster_inertia'] / r['sklearn_inertia']:.4f}, time sklearn/cluster "
                          f"{sk_s / r['cluster_s']:.2f} ({sk_s:.3f} s vs {r['cluster_s']:.3f} s)", flush=True)
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader(); w.writerows(rows)
    print("\nsummary (mean over seeds): input K inertia_ratio(cluster/sklearn) speedup(sklearn_s/cluster_s)")
    for inp in sorted({r["input"] for r in rows}):
        for k in a.k:
            sel = [r for r in rows if r["input"] == inp and r["k"] == k]
            ir = np.mean([r["cluster_inertia"] for r in sel]) / np.mean([r["sklearn_inertia"] for r in sel])
            sp = np.sum([r["sklearn_s"] for r in sel]) / np.sum([r["cluster_s"] for r in sel])
            print(f"{inp} {k} {ir:.4f} {sp:.2f}")
    print(f"wrote {a.csv}")


if __name__ == "__main__":
    sys.exit(main())
