#!/usr/bin/env python3
"""Issue 6's floors from k_sweep.sh's CSVs (sun map = sunrise):
  1. Haar K=200 error ≤ ½ the error of SH with 196 coefficients (order 14), both against the
     uncompressed cube transport (best Haar selection rule, and each rule);
  2. the stored transport ≥ 10× smaller than dense f32 at ≤ 1 % added relative image error
     (every model of the model sweep; the K-sweep model named);
  3. relight K=200 ≤ 20 ms/frame on 2 threads (synthesis: term selection + product; and the
     whole frame, lighting re-projection and image included).

usage: floors.py K_SWEEP.csv MODELS.csv --model NAME [--sun sunrise]
"""
import argparse
import csv


def verdict(ok):
    return "MET" if ok else "MISSED"


def main():
    p = argparse.ArgumentParser()
    p.add_argument("ksweep")
    p.add_argument("models")
    p.add_argument("--model", required=True)
    p.add_argument("--sun", default="sunrise")
    a = p.parse_args()
    rows = [r for r in csv.DictReader(open(a.ksweep)) if r["env"] == a.sun]
    sh196 = next(r for r in rows if r["method"] == "sh" and r["coefficients"] == "196")
    haar200 = [r for r in rows if r["method"].startswith("haar-") and r["k"] == "200"]
    e_sh = float(sh196["rel_err_vs_cube"])
    print(f"floors ({a.sun}):")
    for r in sorted(haar200, key=lambda r: float(r["rel_err_vs_cube"])):
        e = float(r["rel_err_vs_cube"])
        print(f"  1. {r['method']:15s} K=200 error {e:.4f} vs SH 196 {e_sh:.4f}: ratio {e / e_sh:.3f} "
              f"(floor ≤ 0.5): {verdict(e <= 0.5 * e_sh)}")
    models = list(csv.DictReader(open(a.models)))
    col = f"added_rel_err_{a.sun}"
    for m in models:
        err, ratio, packed = float(m[col]), float(m["compression_ratio"]), float(m["packed_ratio"])
        mark = "  <- K-sweep model" if m["model"] == a.model else ""
        print(f"  2. model {m['model']:9s} npz {ratio:6.1f}× (packed {packed:5.1f}×) at added error {err:.4f}: "
              f"{verdict(ratio >= 10 and err <= 0.01)}{mark}")
    for r in haar200:
        s, t, threads = float(r["synthesis_ms"]), float(r["total_ms"]), r["threads"]
        print(f"  3. {r['method']:15s} K=200, {threads} threads: synthesis {s:.2f} ms, whole frame {t:.2f} ms "
              f"(floor ≤ 20): synthesis {verdict(s <= 20)}, frame {verdict(t <= 20)}")


if __name__ == "__main__":
    main()
