#!/usr/bin/env bash
# DTIT at the current defaults (dtit-build's strata, footprints and transfer pick; relight's edge
# samples with their refinement) under the scene's point light and three spots, against full
# global illumination, two gather seeds (issue 14). The references are bench/dtit/spots.sh's
# (mc-render, made here when missing): REF_SPP full (seed 1), REF_SPP/4 full (seed 2, for the
# reference's own noise σ² = rmse²(a, b)/5; "corrected" = √(e² − σ²)), 1024 spp direct; the point
# light against the Mitsuba references (assets/refs). Prints CSV on stdout
# (bench/results/dtit_spot_refine.csv is one run).
# Knobs: BIN (prebuilt binaries; default: build target/release), RES (128), GATHERS (4096),
# KEEP (1024), EDGES (16), REF_SPP (4096), THREADS (2), SEEDS ("0 2").
set -euo pipefail
cd "$(dirname "$0")/../.."
GATHERS=${GATHERS:-4096}; KEEP=${KEEP:-1024}; EDGES=${EDGES:-16}; SEEDS=${SEEDS:-0 2}
. bench/dtit/spots_common.sh
spot_references
echo "seed,light,build_cpu_s,ms_per_frame,total,total_corrected,direct,indirect,indirect_corrected,edge_pixels,refined_pixels"
for seed in $SEEDS; do
  model=$TMP/defaults_s$seed.npz
  /usr/bin/time -f "%U %S" -o "$TMP/time" "$BIN/dtit-build" $SCENE --gathers $GATHERS --width $RES --height $RES --pixel-samples 4 \
    --bounces 8 --keep-top $KEEP --seed $seed --threads "$THREADS" --quiet -o "$model"
  cpu=$(awk '{print $1 + $2}' "$TMP/time")
  for L in point scene_spot steep_spot held_out_spot; do
    out=$TMP/defaults_s${seed}_$L
    light_refs $L
    "$BIN/relight" "$model" "${lights[@]}" --edge-samples $EDGES --frames 8 --threads "$THREADS" --quiet -o "$out.exr" --timings "$out.json"
    t=$(rel "$out.exr" $full); d=$(rel "$out.direct.exr" $direct); i=$(rel "$out.indirect.exr" $full --minus $direct)
    python3 - "$seed" "$L" "$cpu" "$out.json" "$t" "$d" "$i" "$nt" "$ni" <<'PY'
import json, sys
seed, light, cpu, timings = sys.argv[1:5]
t, d, i, nt, ni = map(float, sys.argv[5:10])
j = json.load(open(timings))
c = lambda e, n: max(e * e - n * n, 0.0) ** 0.5
print(f"{seed},{light},{float(cpu):.2f},{j['median_ms']['total']:.1f},{100*t:.2f},{100*c(t, nt):.2f},{100*d:.2f},"
      f"{100*i:.2f},{100*c(i, ni):.2f},{j['edge_pixels_per_frame']:.0f},{j['refined_pixels_per_frame']:.0f}")
PY
  done
done
