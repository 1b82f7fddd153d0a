#!/usr/bin/env python3
"""The table of `make bench-rays`: per ray set, relume's traversals against Embree on the same
rays, rays/s per core (thread CPU time) on 1 and 2 threads, wall rays/s, rows/s, and the ratio
relume/Embree per core. The whole-run row compares raytrace-transport's wall rate (load + build
+ trace + write) with Embree's rays / (build + trace) on the texel set. `vs bvh4` is the per-core
ratio to relume-bvh4 measured in the same run (relume-packet's packets against single rays)."""
import csv
import sys

path = sys.argv[1]
lines = open(path).read().splitlines()
builds = {}
for l in lines:
    if l.startswith("# ") and "build_seconds=" in l:
        name, value = l[2:].split(" build_seconds=")
        builds[name] = float(value)
rows = list(csv.DictReader(l for l in lines if not l.startswith("#")))
rate = {(r["set"], r["tracer"], r["threads"], r["clock"]): r for r in rows}
sets = [s for s in dict.fromkeys(r["set"] for r in rows) if s != "whole"]
print(f"{'set':9} {'tracer':14} {'thr':>3} {'Mrays/CPU-s':>11} {'Mrays/s wall':>12} {'rows/s':>9} {'vs Embree/core':>14} {'vs bvh4':>7}")
for s in sets:
    for threads in ("1", "2"):
        embree = rate.get((s, "embree", threads, "cpu"))
        bvh4 = rate.get((s, "relume-bvh4", threads, "cpu"))
        for tracer in ("relume-bvh4", "relume-shared", "relume-packet", "obvhs-bvh2", "embree"):
            cpu, wall = rate.get((s, tracer, threads, "cpu")), rate.get((s, tracer, threads, "wall"))
            if not cpu:
                continue
            ratio = float(cpu["rays_per_s"]) / float(embree["rays_per_s"]) if embree else float("nan")
            own = float(cpu["rays_per_s"]) / float(bvh4["rays_per_s"]) if bvh4 else float("nan")
            print(f"{s:9} {tracer:14} {threads:>3} {float(cpu['rays_per_s']) / 1e6:11.2f} "
                  f"{float(wall['rays_per_s']) / 1e6:12.2f} {float(cpu['rows_per_s']):9.0f} {ratio:14.2f} {own:7.2f}")
whole = rate.get(("whole", "relume-transport", "1", "wall"))
texels = rate.get(("texels", "embree", "1", "wall"))
if whole and texels and "texels" in builds:
    embree_rate = float(texels["rays"]) / (builds["texels"] + float(texels["seconds"]))
    print(f"whole run (1 thread): raytrace-transport {float(whole['rays_per_s']) / 1e6:.2f} M rays/s "
          f"(load + build + trace + write), Embree build + trace {embree_rate / 1e6:.2f} M rays/s: "
          f"ratio {float(whole['rays_per_s']) / embree_rate:.2f}")
