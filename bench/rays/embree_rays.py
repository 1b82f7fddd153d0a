#!/usr/bin/env python3
"""The Embree 4 half of `make bench-rays` (bench/rays/run.sh).

Reads a ray set that `trace/examples/bench_rays.rs` wrote (triangles, origins, directions, per-ray
t_max, relume's occluded flags), builds an Embree scene through `embreex` (default build quality,
as an application would), and traces every ray with an occlusion query (`rtcOccluded1` per ray in
embreex's compiled loop, RTC_RAY_QUERY_FLAG_INCOHERENT), best of --rounds, on one thread and on
two (two processes forked after the build, each tracing half of the rays: embreex's loop holds
the GIL). Checks that Embree's occluded flags agree with relume's for at least --min-agreement of
the rays (they differ only where a ray grazes an edge within rounding).

The build is timed too (`build_seconds`, TBB held to one CPU by the affinity mask while the
device is made and the BVH built, as in bench/embree/embree_occlusion.py), for the whole-run
comparison (Embree build + trace against relume's load + build + trace + write).

Prints CSV rows on stdout: set,tracer,threads,clock,rays,rows,seconds,rays_per_s,rows_per_s,occluded
and one `#build_seconds=...` comment line. Exit 1 if the agreement is below the threshold, 2 on
bad input.

    pip install numpy embreex
    python3 bench/rays/embree_rays.py DUMP_DIR --set NAME --rows N [--rounds 3]
"""
import argparse
import os
import sys
import time

import numpy as np


def fail(message):
    print(f"embree_rays: error: {message}", file=sys.stderr)
    sys.exit(2)


def load(dump_dir, name, dtype, shape_tail):
    path = os.path.join(dump_dir, name)
    try:
        a = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        fail(f"{path}: {e}")
    if a.dtype != dtype or a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail:
        fail(f"{path}: expected {np.dtype(dtype)} (N{''.join(f', {k}' for k in shape_tail)}), found {a.dtype} {a.shape}")
    return np.ascontiguousarray(a)


def build_scene(triangles):
    from embreex import rtcore, rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    full_mask = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(full_mask)})
    try:
        start = time.perf_counter()
        device = rtcore.EmbreeDevice()
        scene = rtcore_scene.EmbreeScene(device)
        TriangleMesh(scene, triangles)
        one = np.zeros((1, 3), np.float32)
        scene.run(one, one + np.float32(1.0), query="OCCLUDED")  # commits (builds) the BVH
        build = time.perf_counter() - start
    finally:
        os.sched_setaffinity(0, full_mask)
    return device, scene, build


def trace(scene, origins, directions, t_max):
    return scene.run(origins, directions, dists=t_max, query="OCCLUDED") != -1


def best_of(rounds, run):
    best_wall = best_cpu = float("inf")
    result = None
    for _ in range(max(rounds, 1)):
        w0, c0 = time.perf_counter(), time.thread_time()
        result = run()
        best_wall = min(best_wall, time.perf_counter() - w0)
        best_cpu = min(best_cpu, time.thread_time() - c0)
    return best_wall, best_cpu, result


def two_processes(rounds, scene, origins, directions, t_max):
    """Best wall time of two forked processes each tracing half of the rays, and the summed CPU
    time of both; the occluded count."""
    half = len(origins) // 2
    parts = [slice(0, half), slice(half, len(origins))]
    best_wall = best_cpu = float("inf")
    occluded = 0
    for _ in range(max(rounds, 1)):
        pipes, pids = [], []
        go_r, go_w = os.pipe()
        for part in parts:
            r, w = os.pipe()
            pid = os.fork()
            if pid == 0:
                os.close(r)
                os.read(go_r, 1)
                c0 = time.thread_time()
                flags = trace(scene, origins[part], directions[part], t_max[part])
                os.write(w, f"{time.thread_time() - c0} {int(flags.sum())}".encode())
                os._exit(0)
            os.close(w)
            pipes.append(r)
            pids.append(pid)
        time.sleep(0.05)
        w0 = time.perf_counter()
        os.write(go_w, b"xx")
        results = [os.read(r, 100).decode().split() for r in pipes]
        wall = time.perf_counter() - w0
        for pid in pids:
            os.waitpid(pid, 0)
        best_wall = min(best_wall, wall)
        best_cpu = min(best_cpu, sum(float(c) for c, _ in results))
        occluded = sum(int(o) for _, o in results)
    return best_wall, best_cpu, occluded


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("dump_dir")
    p.add_argument("--set", required=True, help="the ray set's name, for the CSV")
    p.add_argument("--rows", type=int, required=True, help="rows (origins) of the ray set, for rows/s")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--min-agreement", type=float, default=0.999)
    args = p.parse_args()

    triangles = load(args.dump_dir, "triangles.npy", np.float32, (3, 3))
    origins = load(args.dump_dir, "origins.npy", np.float32, (3,))
    directions = load(args.dump_dir, "directions.npy", np.float32, (3,))
    t_max = load(args.dump_dir, "t_max.npy", np.float32, ())
    relume = load(args.dump_dir, "occluded.npy", np.uint8, ()).astype(bool)
    n = len(origins)
    if not (len(directions) == len(t_max) == len(relume) == n):
        fail(f"{args.dump_dir}: arrays of different lengths")

    device, scene, build = build_scene(triangles)
    wall, cpu, embree = best_of(args.rounds, lambda: trace(scene, origins, directions, t_max))
    agree = float(np.mean(embree == relume))
    print(f"embree: {len(triangles)} triangles, {n} rays, build {build:.3f} s; agreement with relume "
          f"{100 * agree:.4f}% ({int(np.sum(embree & ~relume))} occluded only for Embree, "
          f"{int(np.sum(relume & ~embree))} only for relume)", file=sys.stderr)
    wall2, cpu2, occluded2 = two_processes(args.rounds, scene, origins, directions, t_max)

    print(f"#build_seconds={build:.6f}")
    print("set,tracer,threads,clock,rays,rows,seconds,rays_per_s,rows_per_s,occluded")
    for threads, clock, seconds, occ in ((1, "wall", wall, int(embree.sum())), (1, "cpu", cpu, int(embree.sum())),
                                         (2, "wall", wall2, occluded2), (2, "cpu", cpu2, occluded2)):
        print(f"{args.set},embree,{threads},{clock},{n},{args.rows},{seconds:.6f},{n / seconds:.0f},"
              f"{args.rows / seconds:.0f},{occ}")
    if agree < args.min_agreement:
        print(f"embree_rays: agreement {agree:.6f} below --min-agreement {args.min_agreement}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
