#!/usr/bin/env python3
"""Clustered PCA sweep: error of the relit image versus storage, for K clusters × R components,
static versus iterative CPCA, k-means++ versus random seeding, with relight ms/frame.

For one dense transport matrix T (vertex rows, with its sidecar):
  1. `relight T.npy` gives the uncompressed image (the "dense" reference);
  2. for every K (K = 1 is global PCA: one cluster, seeding irrelevant) and seeding,
     `cluster --k K --init INIT` gives the labels; for every R, `pca-fit --mode cpca --rank R`
     gives the static model and `--iterate N` the iterative one;
  3. `relight MODEL.npz` (relighting straight from the model: lighting projected onto every
     cluster's mean and basis, then R multiply-adds per row) gives the image and ms/frame;
  4. `img-compare` gives the relative RMSE inside the Mitsuba mask against the dense image and
     against an mc-render reference (independent path tracer).
Once, it also checks that relighting the model equals relighting its dense reconstruction
(the `reconstruct` example of pca-fit) — the 1e-5 equivalence the tests guarantee.

Storage is pca-fit's storage_bytes (float32 means, basis rows and coefficients, int32 labels).
Writes CSV_PATH (one row per model) and SVG_PATH (matplotlib) and prints the
iterative-versus-static table.

    python3 bench/cpca/sweep.py T.npy --ref MC.exr [--k 1 16 64 256] [--r 1 2 4 8 16]
        [--iterate 10] [--threads 2] [--csv bench/results/cpca_sweep.csv]
"""
import argparse, csv, json, math, os, subprocess, sys, time
from common import machine, run_tool, load_json


def compare(bin_dir, test, ref, mask):
    out = subprocess.run([os.path.join(bin_dir, "img-compare"), test, ref, "--mask", mask],
                         capture_output=True, text=True, check=True).stdout.split()
    return float(out[out.index("rel_rmse") + 1])


def relight(a, model, exr, timings):
    run_tool([os.path.join(a.bin, "relight"), model, "--env", a.env, "--width", str(a.width),
              "--height", str(a.height), "--frames", str(a.frames), "--threads", str(a.threads),
              "--quiet", "-o", exr, "--timings", timings])
    return load_json(timings)["median_ms"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("transport")
    ap.add_argument("--ref", required=True, help="mc-render reference EXR at --width × --height (or a multiple)")
    ap.add_argument("--env", default="assets/envmaps/courtyard.exr")
    ap.add_argument("--mask", default="assets/refs/bunny_mask.exr")
    ap.add_argument("--bin", default="target/release")
    ap.add_argument("--reconstruct", default="target/release/examples/reconstruct")
    ap.add_argument("--k", type=int, nargs="+", default=[1, 16, 64, 256])
    ap.add_argument("--r", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--inits", nargs="+", default=["kmeans++", "random"])
    ap.add_argument("--iterate", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--frames", type=int, default=16)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--work", default="bench/results/tmp/cpca/sweep")
    ap.add_argument("--csv", default="bench/results/cpca_sweep.csv")
    ap.add_argument("--svg", default="bench/results/cpca_sweep.svg")
    a = ap.parse_args()
    tag = os.path.splitext(os.path.basename(a.transport))[0]
    work = os.path.join(a.work, tag)
    os.makedirs(work, exist_ok=True)
    os.makedirs(os.path.dirname(a.csv) or ".", exist_ok=True)
    host = machine()
    print(f"{host}; load average {os.getloadavg()[0]:.2f}; {a.transport}", flush=True)

    dense_exr = os.path.join(work, "dense.exr")
    dense_ms = relight(a, a.transport, dense_exr, os.path.join(work, "dense.timings.json"))
    shape = load_json(a.transport + ".json")["shape"]
    dense_bytes = 4 * shape[0] * shape[1]
    dense_vs_mc = compare(a.bin, dense_exr, a.ref, a.mask)
    print(f"dense {shape[0]}×{shape[1]}: {dense_bytes} bytes, vs mc-render {dense_vs_mc:.5f}, "
          f"synthesis {dense_ms['synthesis']:.3f} ms/frame", flush=True)
    rows = [dict(machine=host, input=tag, k=0, r=0, init="-", variant="dense", storage_bytes=dense_bytes,
                 transport_rel_sq_error=0.0, image_rel_rmse_vs_dense=0.0, image_rel_rmse_vs_mc=dense_vs_mc,
                 relight_synthesis_ms=dense_ms["synthesis"], relight_total_ms=dense_ms["total"],
                 cluster_s=0.0, fit_s=0.0, passes=0, clusters_used=0)]
    equivalence = None
    check_at = (64, 8, "static") if 64 in a.k and 8 in a.r else (a.k[-1], a.r[-1], "static")
    for k in a.k:
        for init in (["-"] if k == 1 else a.inits):
            labels = os.path.join(work, f"labels_k{k}_{init.replace('+', 'p')}.npy")
            run_tool([os.path.join(a.bin, "cluster"), a.transport, "--k", str(k), "--init",
                      "kmeans++" if init == "-" else init, "--seed", str(a.seed), "--threads", str(a.threads),
                      "--quiet", "-o", labels])
            cluster_s = load_json(labels.replace(".npy", ".report.json"))["seconds"]["cluster"]
            for r in a.r:
                for variant in ["static", "iterative"]:
                    name = f"{variant}_k{k}_r{r}_{init.replace('+', 'p')}"
                    model = os.path.join(work, name + ".npz")
                    cmd = [os.path.join(a.bin, "pca-fit"), a.transport, "--mode", "cpca", "--labels", labels,
                           "--rank", str(r), "--threads", str(a.threads), "--quiet", "-o", model]
                    if variant == "iterative":
                        cmd += ["--iterate", str(a.iterate)]
                    run_tool(cmd)
                    rep = load_json(os.path.join(work, name + ".report.json"))
                    exr = os.path.join(work, name + ".exr")
                    ms = relight(a, model, exr, os.path.join(work, name + ".timings.json"))
                    row = dict(machine=host, input=tag, k=k, r=r, init=init, variant=variant,
                               storage_bytes=rep["storage_bytes"],
                               transport_rel_sq_error=rep["relative_squared_error"],
                               image_rel_rmse_vs_dense=compare(a.bin, exr, dense_exr, a.mask),
                               image_rel_rmse_vs_mc=compare(a.bin, exr, a.ref, a.mask),
                               relight_synthesis_ms=ms["synthesis"], relight_total_ms=ms["total"],
                               cluster_s=cluster_s, fit_s=rep["seconds"]["fit"],
                               passes=len(rep["rows_moved_per_pass"]),
                               clusters_used=sum(1 for c in rep["per_cluster"] if c["rows"] > 0))
                    rows.append(row)
                    print(f"{name:28} {row['storage_bytes']:9d} B  transport {row['transport_rel_sq_error']:.3e}  "
                          f"image vs dense {row['image_rel_rmse_vs_dense']:.5f} vs mc {row['image_rel_rmse_vs_mc']:.5f}  "
                          f"synthesis {ms['synthesis']:.3f} ms", flush=True)
                    if equivalence is None and (k, r, variant) == check_at:
                        dense_hat = os.path.join(work, name + ".reconstructed.npy")
                        run_tool([a.reconstruct, model, "-o", dense_hat])
                        hat_exr = os.path.join(work, name + ".reconstructed.exr")
                        relight(a, dense_hat, hat_exr, os.path.join(work, name + ".reconstructed.timings.json"))
                        equivalence = (name, compare(a.bin, exr, hat_exr, a.mask))
                        print(f"  relight(model) vs relight(reconstruct_dense(model)): rel RMSE {equivalence[1]:.2e}", flush=True)
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader(); w.writerows(rows)

    print("\niterative vs static at equal K, R, seeding (same storage up to emptied clusters): "
          "error ratio iterative/static")
    print(f"{'K':>4} {'R':>3} {'init':9} {'bytes s/i':>19} {'transport':>9} {'img vs dense':>12} {'img vs mc':>9}")
    ratios_t, ratios_i = [], []
    for s in [q for q in rows if q["variant"] == "static"]:
        it = next(q for q in rows if q["variant"] == "iterative" and (q["k"], q["r"], q["init"]) == (s["k"], s["r"], s["init"]))
        rt = it["transport_rel_sq_error"] / s["transport_rel_sq_error"] if s["transport_rel_sq_error"] > 0 else 1.0
        ri = it["image_rel_rmse_vs_dense"] / s["image_rel_rmse_vs_dense"] if s["image_rel_rmse_vs_dense"] > 0 else 1.0
        rm = it["image_rel_rmse_vs_mc"] / s["image_rel_rmse_vs_mc"]
        if s["k"] > 1:
            ratios_t.append(rt); ratios_i.append(ri)
        print(f"{s['k']:4} {s['r']:3} {s['init']:9} {s['storage_bytes']:9}/{it['storage_bytes']:<9} {rt:9.3f} {ri:12.3f} {rm:9.3f}")
    gm = lambda v: math.exp(sum(math.log(x) for x in v) / len(v)) if v else float("nan")
    print(f"geometric mean over K > 1: transport error ×{gm(ratios_t):.3f}, image error vs dense ×{gm(ratios_i):.3f}; "
          f"iterative better in {sum(x < 1 for x in ratios_t)}/{len(ratios_t)} (transport), "
          f"{sum(x < 1 for x in ratios_i)}/{len(ratios_i)} (image)")
    if equivalence:
        print(f"equivalence: relight({equivalence[0]}) vs relight(reconstructed dense): rel RMSE {equivalence[1]:.2e}")
    plot(rows, a, tag, dense_vs_mc)
    print(f"wrote {a.csv} and {a.svg}")


def plot(rows, a, tag, dense_vs_mc):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing (pip install matplotlib): no plot", file=sys.stderr)
        return
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    style = {("static", "kmeans++"): ("tab:blue", "--"), ("iterative", "kmeans++"): ("tab:blue", "-"),
             ("static", "random"): ("tab:orange", "--"), ("iterative", "random"): ("tab:orange", "-"),
             ("static", "-"): ("tab:gray", "--"), ("iterative", "-"): ("tab:gray", "-")}
    markers = dict(zip(a.k, "osD^v<>"))
    for ax, key, title in [(axes[0], "image_rel_rmse_vs_dense", "vs uncompressed transport (relit)"),
                           (axes[1], "image_rel_rmse_vs_mc", "vs mc-render (path-traced)")]:
        for (variant, init), (color, ls) in style.items():
            for k in a.k:
                sel = sorted([q for q in rows if (q["variant"], q["init"], q["k"]) == (variant, init, k)],
                             key=lambda q: q["storage_bytes"])
                if not sel:
                    continue
                label = f"{variant}, {'PCA (K=1)' if init == '-' else init}" if k == a.k[-1] or init == "-" else None
                ax.plot([q["storage_bytes"] / 1024 for q in sel], [max(q[key], 1e-7) for q in sel], color=color,
                        ls=ls, marker=markers[k], ms=5, lw=1.2, label=label)
        dense = next(q for q in rows if q["variant"] == "dense")
        if key == "image_rel_rmse_vs_mc":
            ax.axhline(dense_vs_mc, color="k", lw=0.8, ls=":", label="uncompressed transport")
        ax.axvline(dense["storage_bytes"] / 1024, color="k", lw=0.8, ls="-.")
        ax.set_xscale("log"); ax.set_yscale("log")
        ax.set_xlabel("storage (KiB; dash-dot: dense matrix)"); ax.set_ylabel("relative RMSE of the relit image (in mask)")
        ax.set_title(title); ax.grid(True, which="both", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    handles += [plt.Line2D([], [], color="k", marker=markers[k], ls="none") for k in a.k]
    labels += [f"K = {k}" for k in a.k]
    axes[0].legend(handles, labels, fontsize=8)
    axes[1].legend(fontsize=8)
    fig.suptitle(f"Clustered PCA of {tag}: R ∈ {a.r} along each line, {a.iterate} iterative passes at most")
    fig.tight_layout()
    fig.savefig(a.svg)


if __name__ == "__main__":
    sys.exit(main())
