#!/usr/bin/env python3
"""`cluster` versus scikit-learn KMeans(init='k-means++', n_init=1) on the same matrices, K,
seeds, tolerance and thread count.

The two use the same stop rule (`cluster --stop total-shift`, the default, is scikit-learn's:
Σ_k ‖Δc_k‖² ≤ tol · mean per-column variance) and the same greedy k-means++ (2 + ⌊ln K⌋
candidates per step), but different random streams, so a given seed reaches a different local
minimum in each: inertias are compared per seed and as a mean over seeds.

Times: scikit-learn's `fit` against `cluster`'s own compute time (its report's
seconds.cluster: validation, centring, seeding and Lloyd, no file I/O; the process wall time
is in the CSV too). threadpoolctl limits scikit-learn's OpenMP/BLAS threads to --threads;
`cluster --threads` likewise. Each (input, K, seed, threads) is timed --repeat times,
alternating the two; the CSV has every repetition, the summary the median and the spread
(min–max).

    python3 bench/cpca/bench_cluster.py IN.npy... [--cluster target/release/cluster]
        [--k 16 64 256] [--seeds 0 1] [--threads 1 2] [--repeat 3] [--stop total-shift]
        [--csv bench/results/cpca_cluster.csv]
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
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--max-iter", type=int, default=300)
    ap.add_argument("--stop", nargs="+", default=["total-shift"], choices=["total-shift", "max-shift"])
    ap.add_argument("--csv", default="bench/results/cpca_cluster.csv")
    a = ap.parse_args()
    os.makedirs(os.path.dirname(a.csv) or ".", exist_ok=True)
    rows = []
    host = machine()
    load = os.getloadavg()[0]
    print(f"{host}, load average at start {load:.2f}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for inp in a.inputs:
            x = np.load(inp)
            for k in a.k:
                for seed in a.seeds:
                    for threads in a.threads:
                        for rep in range(a.repeat):
                            with threadpool_limits(threads):
                                t = time.perf_counter()
                                km = KMeans(n_clusters=k, init="k-means++", n_init=1, random_state=seed,
                                            max_iter=a.max_iter, tol=a.tol).fit(x)
                                sk_s = time.perf_counter() - t
                            for stop in a.stop:
                                out = os.path.join(tmp, "labels.npy")
                                wall = run_tool([a.cluster, inp, "--k", str(k), "--seed", str(seed),
                                                 "--tol", str(a.tol), "--max-iter", str(a.max_iter),
                                                 "--stop", stop, "--threads", str(threads), "--quiet", "-o", out])
                                rep_json = load_json(os.path.join(tmp, "labels.report.json"))
                                rows.append(dict(
                                    machine=host, load_avg_1min=round(os.getloadavg()[0], 2),
                                    input=os.path.basename(inp), rows=x.shape[0], cols=x.shape[1], k=k,
                                    seed=seed, threads=threads, repetition=rep, stop=stop, tol=a.tol,
                                    sklearn_inertia=float(km.inertia_), cluster_inertia=rep_json["inertia"],
                                    sklearn_iterations=int(km.n_iter_), cluster_iterations=rep_json["iterations"],
                                    sklearn_s=sk_s, cluster_s=rep_json["seconds"]["cluster"], cluster_wall_s=wall))
                                r = rows[-1]
                                print(f"{r['input']} K={k} seed={seed} threads={threads} rep={rep} {stop}: "
                                      f"inertia cluster/sklearn {r['cluster_inertia'] / r['sklearn_inertia']:.4f}, "
                                      f"iterations {r['cluster_iterations']} vs {r['sklearn_iterations']}, "
                                      f"time sklearn/cluster {sk_s / r['cluster_s']:.2f} "
                                      f"({sk_s:.3f} s vs {r['cluster_s']:.3f} s)", flush=True)
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader(); w.writerows(rows)
    print("\nsummary: inertia ratio = mean cluster / mean sklearn inertia over seeds; "
          "time = median over repetitions [min–max], summed over seeds; speedup = sklearn / cluster")
    print(f"{'input':24} {'K':>4} {'thr':>3} {'stop':12} {'inertia':>8} {'iters c/s':>10} "
          f"{'sklearn s':>22} {'cluster s':>22} {'speedup':>18}")
    for inp in sorted({r["input"] for r in rows}):
        for k in a.k:
            for threads in a.threads:
                for stop in a.stop:
                    sel = [r for r in rows if (r["input"], r["k"], r["threads"], r["stop"]) == (inp, k, threads, stop)]
                    if not sel:
                        continue
                    first = [r for r in sel if r["repetition"] == 0]
                    ir = np.mean([r["cluster_inertia"] for r in first]) / np.mean([r["sklearn_inertia"] for r in first])
                    it = (np.mean([r["cluster_iterations"] for r in first]), np.mean([r["sklearn_iterations"] for r in first]))
                    # Per repetition, the time summed over seeds.
                    per_rep = lambda key: np.array([sum(r[key] for r in sel if r["repetition"] == q) for q in range(a.repeat)])
                    sk, cl = per_rep("sklearn_s"), per_rep("cluster_s")
                    ratios = sk / cl
                    print(f"{inp:24} {k:4} {threads:3} {stop:12} {ir:8.4f} {it[0]:5.0f}/{it[1]:<4.0f} "
                          f"{np.median(sk):8.3f} [{sk.min():.3f}–{sk.max():.3f}] "
                          f"{np.median(cl):8.3f} [{cl.min():.3f}–{cl.max():.3f}] "
                          f"{np.median(ratios):6.2f} [{ratios.min():.2f}–{ratios.max():.2f}]")
    print(f"wrote {a.csv}")


if __name__ == "__main__":
    sys.exit(main())
