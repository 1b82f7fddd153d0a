#!/usr/bin/env bash
# DTIT under spot lights against full global illumination (issue 14): the gathers' direct light
# at the gather point alone (default) against averaged over --gather-footprint M points of each
# gather's stratum, two gather seeds each, for three spots (bench/dtit/spots/*.json: the Cornell
# spot asset's light, a hard-edged steep spot, a held-out spot aimed across the box) and the
# scene's point light. References: mc-render full GI (REF_SPP, seed 1) and direct (max depth 2);
# a second full render (REF_SPP/4, seed 2) gives the reference's own noise, σ² = rmse²(a, b)/5,
# and the table adds the noise-corrected error √(e² − σ²). The point light is compared with the
# Mitsuba references (assets/refs). Writes bench/results/dtit_spots.csv.
# Knobs: BIN (prebuilt binaries; default: build target/release), RES (128), GATHERS (4096), KEEP (1024), EDGES (16), M (16), REF_SPP (4096), THREADS (2),
# BUILD_EXTRA (more dtit-build flags for every model, e.g. "--gather-strata connected --footprint-region seen --transfer-samples 4").
# About an hour of CPU at the defaults (the references are most of it).
set -euo pipefail
cd "$(dirname "$0")/../.."
GATHERS=${GATHERS:-4096}; KEEP=${KEEP:-1024}; EDGES=${EDGES:-16}; M=${M:-16}
. bench/dtit/spots_common.sh
spot_references
echo "# $(nproc) cores, load $(cut -d' ' -f1 /proc/loadavg); res $RES gathers $GATHERS keep $KEEP edges $EDGES footprint $M ref_spp $REF_SPP build_extra ${BUILD_EXTRA:-none}" > ${CSV:=bench/results/dtit_spots.csv}
echo "light,footprint,seed,precompute_cpu_s,ms_per_frame,total,direct,indirect,indirect_mean_ratio,ref_noise_total,ref_noise_indirect,total_corrected,indirect_corrected" >> $CSV
for fp in 1 $M; do for seed in 0 2; do
  model=$TMP/m${fp}_s$seed.npz
  /usr/bin/time -f "%U %S" -o "$TMP/time" "$BIN/dtit-build" $SCENE --gathers $GATHERS --width $RES --height $RES --pixel-samples 4 --bounces 8 \
    --keep-top $KEEP --gather-footprint $fp --seed $seed --threads "$THREADS" --quiet -o "$model" ${BUILD_EXTRA:-}
  cpu=$(awk '{print $1 + $2}' "$TMP/time")
  for L in point scene_spot steep_spot held_out_spot; do
    out=$TMP/${L}_m${fp}_s$seed
    light_refs $L
    "$BIN/relight" "$model" "${lights[@]}" --edge-samples $EDGES --frames 8 --threads "$THREADS" --quiet -o "$out.exr" --timings "$out.json"
    t=$(rel "$out.exr" $full); d=$(rel "$out.direct.exr" $direct); i=$(rel "$out.indirect.exr" $full --minus $direct)
    ratio=$("$BIN/img-compare" "$out.indirect.exr" $full --minus $direct --mask $MASK | awk '{print $8}')
    python3 - "$L" $fp $seed $cpu "$out.json" $t $d $i $ratio $nt $ni >> $CSV <<'PY'
import json, sys
l, fp, seed, cpu, timings, t, d, i, ratio, nt, ni = sys.argv[1:]
ms = json.load(open(timings))["median_ms"]["total"]
t, d, i, nt, ni = map(float, (t, d, i, nt, ni))
c = lambda e, n: max(e * e - n * n, 0.0) ** 0.5
print(f"{l},{fp},{seed},{float(cpu):.1f},{ms:.1f},{100*t:.2f},{100*d:.2f},{100*i:.2f},{ratio},{100*nt:.2f},{100*ni:.2f},{100*c(t, nt):.2f},{100*c(i, ni):.2f}")
PY
  done
done; done
column -s, -t < $CSV
