#!/usr/bin/env python3
"""loo_table.py LOO.csv: the markdown table of bench/wavelet/loo.sh — added rendered error (%)
per map (rows) and selection (columns); the ten maps held out one at a time (map-dependent
priors from the other nine), then the two maps no fold saw, then the worst of the ten and how
many of the ten are at most 1 %."""
import csv, sys

rows = list(csv.DictReader(open(sys.argv[1])))
methods = list(dict.fromkeys(r["method"] for r in rows))
maps = list(dict.fromkeys(r["map"] for r in rows))
cell = {(r["method"], r["map"]): r for r in rows}
never = {r["map"] for r in rows if r["fold"] == "never-seen"}
print("| map | " + " | ".join(methods) + " |")
print("|---|" + "---|" * len(methods))
ten = [m for m in maps if m not in never and m not in {"dawn", "lamp_room"}]
for m in ten + [m for m in maps if m not in ten]:
    label = m + (" (never seen)" if m not in ten else "")
    print(f"| {label} | " + " | ".join(f"{100 * float(cell[(x, m)]['added_rel_rmse']):.2f}" if (x, m) in cell else "—" for x in methods) + " |")
for what, fn in [("worst of ten", lambda v: f"{100 * max(v):.2f}"), ("≤ 1 % (of ten)", lambda v: str(sum(e <= 0.01 for e in v)))]:
    vals = [[float(cell[(x, m)]["added_rel_rmse"]) for m in ten if (x, m) in cell] for x in methods]
    print(f"| {what} | " + " | ".join(fn(v) if v else "—" for v in vals) + " |")
kept = [max(float(r["kept_per_row"]) for r in rows if r["method"] == x) for x in methods]
print("| kept per row (mean, largest fold) | " + " | ".join(f"{k:.1f}" for k in kept) + " |")
