#!/usr/bin/env bash
# Side-by-side incoherent occlusion rays on the default scene: relume (SceneAccel::occluded,
# obvhs BVH2) against Embree 4 (rtcOccluded1 through the embreex package), the same rays.
#
# trace/examples/occlusion_dump.rs makes the ray set (from every vertex, cosine-distributed
# directions, t_max = inf), writes it with the triangles to $DUMP, and times relume on 1 and 2
# threads; bench/embree/embree_occlusion.py traces the same rays with Embree on one thread and
# checks that the occluded flags agree (>= 99.9 % of rays). Each of $EMBREE_REPEATS repeats runs
# both back to back; bench/results/embree.csv gets every row, and the table below gives the
# relume/Embree ratio per repeat and its spread.
#
# Columns: run (repeat), load1 (1-minute load average when the repeat started), tracer,
# threads, clock, rays, seconds (best of 5 passes), rays_per_s, occluded. clock = wall: elapsed
# time; clock = cpu: CPU time of the tracing threads summed, so its rays_per_s is per busy core,
# and time lost to other processes on a shared machine does not count against it.
#
#   EMBREE_REPEATS (default 3)          repeats of the pair
#   EMBREE_RAYS_PER_VERTEX (default 256)
#   EMBREE_ROUNDS (default 5)           timed passes per measurement (best kept)
set -euo pipefail
cd "$(dirname "$0")/../.."
REPEATS=${EMBREE_REPEATS:-3}
PER_VERTEX=${EMBREE_RAYS_PER_VERTEX:-256}
ROUNDS=${EMBREE_ROUNDS:-5}
SCENE=assets/bunny/bunny_on_plane.gltf
DUMP=bench/results/tmp/embree
CSV=bench/results/embree.csv
EXAMPLE=target/release/examples/occlusion_dump

python3 -c "import numpy, embreex" 2>/dev/null \
  || { echo "run.sh: error: needs numpy and embreex (pip install numpy embreex)" >&2; exit 2; }
cargo build --release --example occlusion_dump -p relume-trace
mkdir -p "$DUMP"

machine="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores, $(awk '/MemTotal/{printf "%.0f GiB", $2/1048576}' /proc/meminfo)"
echo "machine: $machine" >&2
{
  echo "# machine: $machine; embreex $(python3 -c 'from importlib.metadata import version; print(version("embreex"))'); scene $SCENE, $PER_VERTEX rays per vertex, best of $ROUNDS"
  echo "run,load1,tracer,threads,clock,rays,seconds,rays_per_s,occluded"
} > "$DUMP/embree.csv.tmp"

for run in $(seq 1 "$REPEATS"); do
  load1=$(cut -d' ' -f1 /proc/loadavg)
  echo "repeat $run/$REPEATS, load average $load1" >&2
  "$EXAMPLE" "$DUMP" --scene "$SCENE" --rays-per-vertex "$PER_VERTEX" --rounds "$ROUNDS" \
    | tail -n +2 | sed "s/^/$run,$load1,/" >> "$DUMP/embree.csv.tmp"
  python3 bench/embree/embree_occlusion.py "$DUMP" --rounds "$ROUNDS" \
    | tail -n +2 | sed "s/^/$run,$load1,/" >> "$DUMP/embree.csv.tmp"
done
mv "$DUMP/embree.csv.tmp" "$CSV"
echo "wrote $CSV" >&2

# relume / Embree per repeat, one thread each (and relume's 2-thread wall rate against it).
python3 - "$CSV" <<'EOF'
import csv, statistics, sys
rows = [r for r in csv.DictReader(l for l in open(sys.argv[1]) if not l.startswith("#"))]
rate = {(r["run"], r["tracer"], r["threads"], r["clock"]): float(r["rays_per_s"]) for r in rows}
runs = sorted({r["run"] for r in rows}, key=int)
load = {r["run"]: r["load1"] for r in rows}
print(f"{'run':>3} {'load1':>5} | {'relume 1T':>9} {'Embree 1T':>9} {'ratio':>5} | "
      f"{'relume 1T':>9} {'Embree 1T':>9} {'ratio':>5} | {'relume 2T':>9}")
print(f"{'':>9} | {'M rays/s per CPU-second':^31} | {'M rays/s wall':^31} | {'wall':>9}")
ratios = {"cpu": [], "wall": []}
for run in runs:
    cells = []
    for clock in ("cpu", "wall"):
        rel, emb = rate[(run, "relume", "1", clock)], rate[(run, "embree", "1", clock)]
        ratios[clock].append(rel / emb)
        cells.append(f"{rel / 1e6:9.2f} {emb / 1e6:9.2f} {rel / emb:5.2f}")
    two = rate.get((run, "relume", "2", "wall"), float("nan"))
    print(f"{run:>3} {load[run]:>5} | {cells[0]} | {cells[1]} | {two / 1e6:9.2f}")
for clock in ("cpu", "wall"):
    r = ratios[clock]
    print(f"relume/Embree, one thread, {clock:>4} clock: median {statistics.median(r):.2f} "
          f"(min {min(r):.2f}, max {max(r):.2f}, {len(r)} repeats)")
EOF
