#!/usr/bin/env bash
# make bench-rays: relume's visibility against Embree 4 (embreex) on the same rays, side by side
# in one run, one thread and two (issue 12).
#
# Ray sets (trace/examples/bench_rays.rs writes each, with relume's answers, and times relume's
# traversals; bench/rays/embree_rays.py traces the same rays with Embree and checks the answers):
#   vertices  bunny scene, incoherent occlusion from every vertex (256 cosine rays each)
#   gathers   Cornell box, DTIT gather-to-gather segments (RAYS_GATHERS points, facing pairs)
#   texels    the large generated scene (pipelines/large.mk), pixel centres x cube:32 texels
# and the whole-run row: `raytrace-transport --rows pixels --basis cube:32` on the large scene
# (load + build + trace + write, one thread; one fixed ray per texel, the texel set's rays)
# against Embree's build + trace of the texel set.
#
# Output: bench/results/rays.csv (every row of both tracers; clock = wall, or cpu = summed thread
# CPU time, the per-core rate that other processes on a shared machine do not lower) and a
# table of relume/Embree ratios per core. Knobs: RAYS_ROUNDS (3), RAYS_GATHERS (2048),
# RAYS_WIDTH (48, texel set and whole run), LARGE_SCENE (the generated scene's .gltf).
set -euo pipefail
cd "$(dirname "$0")/../.."
ROUNDS=${RAYS_ROUNDS:-3}
GATHERS=${RAYS_GATHERS:-2048}
WIDTH=${RAYS_WIDTH:-48}
LARGE=${LARGE_SCENE:-bench/results/tmp/large/large_scene.gltf}
TMP=bench/results/tmp/rays
CSV=bench/results/rays.csv
EXAMPLE=target/release/examples/bench_rays

python3 -c "import numpy, embreex" 2>/dev/null \
  || { echo "bench/rays/run.sh: error: needs numpy and embreex (pip install numpy embreex)" >&2; exit 2; }
cargo build --quiet --release --example bench_rays -p relume-trace
cargo build --quiet --release --bin raytrace-transport
mkdir -p "$TMP"
machine="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"
{
  echo "# machine: $machine; load average at start $(cut -d' ' -f1-3 /proc/loadavg); embreex $(python3 -c 'from importlib.metadata import version; print(version("embreex"))')"
  echo "set,tracer,threads,clock,rays,rows,seconds,rays_per_s,rows_per_s,occluded"
} > "$TMP/rays.csv"

one_set() { # name, scene, extra args
  local name=$1 scene=$2; shift 2
  echo "== $name ($scene)" >&2
  "$EXAMPLE" "$TMP/$name" --set "$name" --scene "$scene" --rounds "$ROUNDS" "$@" | tail -n +2 >> "$TMP/rays.csv"
  local rows
  rows=$(grep "^$name,relume-bvh4,1,cpu," "$TMP/rays.csv" | cut -d, -f6)
  python3 bench/rays/embree_rays.py "$TMP/$name" --set "$name" --rows "$rows" --rounds "$ROUNDS" > "$TMP/$name.embree.csv"
  grep '^#build_seconds=' "$TMP/$name.embree.csv" | sed "s/^#/# $name /" >> "$TMP/rays.csv"
  grep -v '^#' "$TMP/$name.embree.csv" | tail -n +2 >> "$TMP/rays.csv"
}

one_set vertices assets/bunny/bunny_on_plane.gltf
one_set gathers assets/cornell/cornell_box.gltf --gathers "$GATHERS"
if [ -f "$LARGE" ]; then
  one_set texels "$LARGE" --width "$WIDTH" --cube 32
  # Whole run: relume's wall time for load + build + trace + write, one thread.
  start=$(date +%s.%N)
  target/release/raytrace-transport "$LARGE" --rows pixels --basis cube:32 --width "$WIDTH" --height "$WIDTH" \
    --pixel-samples 1 --texel-sampling fixed --texel-samples 1 --threads 1 --quiet -o "$TMP/whole.npy"
  end=$(date +%s.%N)
  rays=$(sed -n 's/.*"rays_traced": *\([0-9]*\).*/\1/p' "$TMP/whole.npy.json" | head -1)
  python3 -c "import sys; r, s = int(sys.argv[1]), float(sys.argv[3]) - float(sys.argv[2]); print(f'whole,relume-transport,1,wall,{r},{sys.argv[4]},{s:.6f},{r / s:.0f},0,0')" \
    "$rays" "$start" "$end" "$((WIDTH * WIDTH))" >> "$TMP/rays.csv"
  rm -f "$TMP/whole.npy" "$TMP/whole.npy.json"
else
  echo "bench/rays/run.sh: $LARGE missing (make large-scene): texel and whole-run rows skipped" >&2
fi
mv "$TMP/rays.csv" "$CSV"
echo "wrote $CSV" >&2
python3 bench/rays/table.py "$CSV"
