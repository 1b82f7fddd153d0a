#!/usr/bin/env bash
# make dtit-bench: DTIT on the Cornell box against the Mitsuba references (point light).
#   - precompute time, rays, matrix size, per gather count (bench/results/dtit_build.csv)
#   - error (total, indirect, direct) and relight ms/frame versus kept coefficients per row,
#     re-selected from one precompute per gather count (bench/results/dtit_keep.csv)
#   - the images of every point, for the artefact sheet (bench/results/tmp/dtit/)
# Knobs: GATHERS (list), KEEPS (list; the largest is built), RES, SPP, BOUNCES, THREADS.
# The machine is noted in each CSV; cpu_ms (process CPU time) is the contention-free figure.
set -euo pipefail
cd "$(dirname "$0")/../.."
GATHERS=${GATHERS:-"1024 4096 16384"}
KEEPS=${KEEPS:-"16,32,64,128,256,512"}
RES=${RES:-256}
SPP=${SPP:-4}
BOUNCES=${BOUNCES:-8}
THREADS=${THREADS:-2}
SCENE=assets/cornell/cornell_box.gltf
REFS="assets/refs/cornell_point_direct.exr assets/refs/cornell_point_full.exr assets/refs/cornell_mask.exr"
TMP=bench/results/tmp/dtit
mkdir -p "$TMP" bench/results
cargo build --quiet --release -p dtit-build --bins --examples
MACHINE="$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1 /proc/loadavg)"
KMAX=${KEEPS##*,}
echo "# $MACHINE; res $RES spp $SPP bounces $BOUNCES threads $THREADS" > bench/results/dtit_build.csv
echo "gathers,keep,seconds,cpu_seconds,rays,f_nnz,k_nnz,bytes,dense_bytes" >> bench/results/dtit_build.csv
echo "# $MACHINE; res $RES spp $SPP bounces $BOUNCES threads $THREADS" > bench/results/dtit_keep.csv
for N in $GATHERS; do
  model=$TMP/cornell_g$N.npz
  /usr/bin/time -f "%e %U %S" -o "$TMP/time_g$N" nice -n 10 target/release/dtit-build "$SCENE" --gathers "$N" \
    --width "$RES" --height "$RES" --pixel-samples "$SPP" --bounces "$BOUNCES" --keep-top "$KMAX" \
    --threads "$THREADS" --quiet -o "$model"
  python3 - "$model.json" "$TMP/time_g$N" "$N" "$KMAX" >> bench/results/dtit_build.csv <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["statistics"]
wall, user, sys_ = map(float, open(sys.argv[2]).read().split()[-3:])
nnz = s["final_gather_nnz"] + s["bounce_nnz"]
print(f"{sys.argv[3]},{sys.argv[4]},{wall:.1f},{user + sys_:.1f},{s['rays']},{s['final_gather_nnz']},{s['bounce_nnz']},{8 * nnz},{4 * s['dense_entries']}")
PY
  target/release/examples/dtit_sweep "$SCENE" "$model" "$TMP/g$N" "$KEEPS" "$THREADS" 10 $REFS \
    | sed "s/^/$N,/; 1s/^$N,/gathers,/" | { if [ "$N" = "${GATHERS%% *}" ]; then cat; else tail -n +2; fi; } \
    >> bench/results/dtit_keep.csv
done
column -s, -t < bench/results/dtit_build.csv
column -s, -t < bench/results/dtit_keep.csv
# The artefact sheet of the largest gather count: every K next to the reference.
bench/dtit/sheet.sh "$TMP/g${GATHERS##* }" "$KEEPS"
