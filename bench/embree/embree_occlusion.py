#!/usr/bin/env python3
"""The Embree 4 half of the side-by-side occlusion benchmark (bench/embree/run.sh).

Reads the ray set and triangles that `trace/examples/occlusion_dump.rs` wrote (same points, same
directions, t_max = inf), builds an Embree scene through the `embreex` package, traces every ray
with an occlusion query (`EmbreeScene.run(..., query='OCCLUDED')`: one `rtcOccluded1` per ray in
embreex's compiled loop, default flags, i.e. RTC_RAY_QUERY_FLAG_INCOHERENT), best of --rounds,
and checks that Embree's occluded flags agree with relume's (occluded.npy) for at least
--min-agreement of the rays.

Threads: a single-ray query runs on the calling thread; Embree's TBB pool only builds the BVH.
embreex creates its device with no configuration string and this wheel reads no `.embree4`
config file, so "threads=1" cannot be passed: the script instead restricts the process to one
CPU while the device is made and the BVH is built (TBB sizes its pool from the affinity mask),
restores the mask before tracing, and checks that the process's CPU time over the traced part
equals the calling thread's (no other thread worked).

Prints CSV rows on stdout: tracer,threads,clock,rays,seconds,rays_per_s,occluded, with clock
`wall`, or `cpu` (the calling thread's CPU time, which time stolen by other processes on a
shared machine does not inflate). Diagnostics go to stderr. Exit 1 if the agreement is below
the threshold, 2 on bad input.

    pip install numpy embreex
    python3 bench/embree/embree_occlusion.py DUMP_DIR [--rounds 5] [--min-agreement 0.999]
"""
import argparse
import os
import sys
import time

import numpy as np


def fail(message):
    """Bad input: say what and where, exit 2."""
    print(f"embree_occlusion: error: {message}", file=sys.stderr)
    sys.exit(2)


def load(dump_dir, name, dtype, shape_tail):
    """One array of the dump, checked for dtype, trailing shape and finiteness."""
    path = os.path.join(dump_dir, name)
    try:
        a = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        fail(f"{path}: {e}")
    if a.dtype != dtype or a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail:
        shape = "".join(f", {k}" for k in shape_tail)
        fail(f"{path}: expected {np.dtype(dtype)} (N{shape}), found {a.dtype} {a.shape}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        fail(f"{path}: non-finite values")
    return np.ascontiguousarray(a)


def build_scene(triangles):
    """Embree device and scene over the triangles, built with TBB held to one CPU."""
    from embreex import rtcore, rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    full_mask = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(full_mask)})
    try:
        device = rtcore.EmbreeDevice()
        scene = rtcore_scene.EmbreeScene(device)
        TriangleMesh(scene, triangles)
        # embreex commits (builds the BVH) on the first query.
        one = np.zeros((1, 3), np.float32)
        scene.run(one, one + np.float32(1.0), query="OCCLUDED")
    finally:
        os.sched_setaffinity(0, full_mask)
    return device, scene, repr(device), len(os.listdir("/proc/self/task"))


def best_of(rounds, trace):
    """Fastest of `rounds` calls by wall time and by thread CPU time; also the largest ratio of
    process CPU time (all threads) to thread CPU time seen, which is 1 for single-threaded work."""
    best_wall = best_cpu = float("inf")
    worst_spread = 1.0
    result = None
    for _ in range(max(rounds, 1)):
        w0, c0, p0 = time.perf_counter(), time.thread_time(), time.process_time()
        result = trace()
        w1, c1, p1 = time.perf_counter(), time.thread_time(), time.process_time()
        best_wall = min(best_wall, w1 - w0)
        best_cpu = min(best_cpu, c1 - c0)
        worst_spread = max(worst_spread, (p1 - p0) / max(c1 - c0, 1e-9))
    return best_wall, best_cpu, worst_spread, result


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("dump_dir", help="directory written by the occlusion_dump example")
    p.add_argument("--rounds", type=int, default=5, help="timed passes; the fastest is reported")
    p.add_argument("--min-agreement", type=float, default=0.999,
                   help="fraction of rays whose occluded flag must match relume's")
    args = p.parse_args()

    triangles = load(args.dump_dir, "triangles.npy", np.float32, (3, 3))
    origins = load(args.dump_dir, "origins.npy", np.float32, (3,))
    directions = load(args.dump_dir, "directions.npy", np.float32, (3,))
    relume = load(args.dump_dir, "occluded.npy", np.uint8, ())
    n = len(origins)
    if len(directions) != n or len(relume) != n:
        fail(f"{args.dump_dir}: {n} origins, {len(directions)} "
                 f"directions, {len(relume)} relume flags")

    device, scene, version, os_threads = build_scene(triangles)
    print(f"embree: {version} (embreex), {len(triangles)} triangles, {n} rays; "
          f"{os_threads} OS threads in this process after the build", file=sys.stderr)

    # embreex returns 0 (a geometry id) for an occluded ray, -1 otherwise.
    trace = lambda: scene.run(origins, directions, dists=float("inf"), query="OCCLUDED") != -1
    wall, cpu, spread, embree = best_of(args.rounds, trace)
    occluded = int(embree.sum())
    if spread > 1.05:
        print(f"embree: warning: process CPU time was {spread:.2f}x the tracing thread's: "
              "another thread worked during the timed part", file=sys.stderr)

    # Per-call floor: the same number of rays placed far outside the scene's bounds, pointing
    # away, so each query ends at the root box test. What embreex's loop plus an Embree call
    # cost at least; the rest of `wall` is traversal.
    lo, hi = triangles.reshape(-1, 3).min(0), triangles.reshape(-1, 3).max(0)
    far = np.broadcast_to(hi + 10 * (hi - lo), origins.shape).astype(np.float32)
    away = np.broadcast_to(np.float32([0.0, 1.0, 0.0]), origins.shape).astype(np.float32)
    floor_wall, floor_cpu, _, _ = best_of(
        args.rounds, lambda: scene.run(far, away, dists=float("inf"), query="OCCLUDED"))
    print(f"embree: per-call floor (rays missing the root box): {1e9 * floor_cpu / n:.1f} ns/ray "
          f"of {1e9 * cpu / n:.1f} ns/ray thread CPU ({1e9 * floor_wall / n:.1f} of "
          f"{1e9 * wall / n:.1f} wall)", file=sys.stderr)

    relume_flags = relume.astype(bool)
    agree = float(np.mean(embree == relume_flags))
    only_embree = int(np.sum(embree & ~relume_flags))
    only_relume = int(np.sum(relume_flags & ~embree))
    print(f"embree: agreement with relume {100 * agree:.4f}% ({only_embree} occluded only for "
          f"Embree, {only_relume} only for relume; relume occluded {int(relume_flags.sum())}, "
          f"Embree {occluded})", file=sys.stderr)

    print("tracer,threads,clock,rays,seconds,rays_per_s,occluded")
    for clock, seconds in (("wall", wall), ("cpu", cpu)):
        print(f"embree,1,{clock},{n},{seconds:.6f},{n / seconds:.0f},{occluded}")
    if agree < args.min_agreement:
        print(f"embree_occlusion: agreement {agree:.6f} is below --min-agreement "
              f"{args.min_agreement}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
