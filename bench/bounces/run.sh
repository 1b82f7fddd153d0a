#!/usr/bin/env bash
# Interreflection bench: precompute time and error versus bounces and paths per point, and
# rays/s with and without skipping (rows are identical either way) on the default scene and on
# a convex-ish one (bench/bounces/skip.sh). Raw rows: bench/results/bounces.csv,
# bench/results/bounces_skip.csv.
#
#   BENCH_RES (default 64)          pixel rows / reference resolution of the sweep
#   BENCH_REF_SPP (default 1024)    mc-render reference samples per pixel
#   BENCH_MITSUBA (default 1)       also one 256×256 one-bounce run against Mitsuba's reference
#
# The sweep is over independent paths per point, so it asks for `--bounce-estimator paths` and
# one fixed ray per texel (the defaults, a transfer cache and adaptive texels, have their own
# bench: bench/bounces/estimators.sh and bench/texels/run.sh).
#
# Errors: relative RMSE of relight(T, courtyard) against mc-render with --max-depth bounces+2
# (Mitsuba's meaning: 2 = direct, 3 = one bounce) at the same resolution inside
# assets/refs/bunny_mask.exr (img-compare resamples it); the 256×256 run is
# compared with assets/refs/bunny_courtyard_onebounce.exr inside assets/refs/bunny_mask.exr.
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${BIN:-target/release}
RES=${BENCH_RES:-64}
REF_SPP=${BENCH_REF_SPP:-1024}
THREADS=${BENCH_THREADS:-$(nproc)}
SCENE=assets/bunny/bunny_on_plane.gltf
CONVEX=assets/bunny/bunny.obj
ENV=assets/envmaps/courtyard.exr
TMP=bench/results/tmp/bounces
CSV=bench/results/bounces.csv
BASIS=sh:8
mkdir -p "$TMP"
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2], {}, {'d': d}))" "$1" "$2"; }
relrmse() { "$BIN/img-compare" "$@" | awk '/rel_rmse/ {for (i = 1; i <= NF; i++) if ($i ~ /rel_rmse/) {v = $(i + 1); sub(/^[=:]/, "", v); print v; exit}}'; }
MACHINE="$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "machine: $MACHINE, threads $THREADS" >&2

# ---- error and time versus bounces and paths per point (pixel rows) ------------------------
echo "machine,scene,res,basis,bounces,bounce_samples,precompute_s,rays,bounce_rays,rays_per_s,bounce_energy_fractions,rel_rmse_vs_mc" > "$CSV"
for bounces in 0 1 2 3; do
  depth=$((bounces + 2))
  ref=$TMP/mc_depth${depth}_${RES}.exr
  if [ ! -f "$ref" ]; then
    echo "reference: mc-render --max-depth $depth, $REF_SPP spp ..." >&2
    "$BIN/mc-render" "$SCENE" --env "$ENV" --width "$RES" --height "$RES" --spp "$REF_SPP" \
      --max-depth "$depth" --seed 1 --threads "$THREADS" --quiet -o "$ref"
  fi
  samples_list="16 64 256"
  [ "$bounces" = 0 ] && samples_list="1"
  for samples in $samples_list; do
    t=$TMP/T_b${bounces}_s${samples}.npy img=$TMP/relit_b${bounces}_s${samples}.exr
    "$BIN/raytrace-transport" "$SCENE" --rows pixels --basis $BASIS --width "$RES" --height "$RES" \
      --pixel-samples 2 --texel-sampling fixed --texel-samples 1 --bounce-estimator paths \
      --bounces "$bounces" --bounce-samples "$samples" \
      --threads "$THREADS" --quiet -o "$t"
    "$BIN/relight" "$t" --env "$ENV" --quiet -o "$img"
    e=$(relrmse "$img" "$ref" --mask assets/refs/bunny_mask.exr)
    s=$t.json
    row="\"$MACHINE\",bunny_on_plane,$RES,$BASIS,$bounces,$samples,$(json "$s" "d['statistics']['seconds']"),$(json "$s" "d['statistics']['rays_traced']"),$(json "$s" "d['statistics']['bounce_rays']"),$(json "$s" "round(d['statistics']['rays_per_second'])"),\"$(json "$s" "[round(x, 4) for x in d['statistics']['bounce_energy_fractions']]")\",$e"
    echo "$row" >> "$CSV"
    echo "bounces $bounces, $samples paths: $(json "$s" "round(d['statistics']['seconds'], 2)") s, rel RMSE $e" >&2
  done
done

if [ "${BENCH_MITSUBA:-1}" = 1 ]; then
  t=$TMP/T_mitsuba.npy img=$TMP/relit_mitsuba.exr
  "$BIN/raytrace-transport" "$SCENE" --rows pixels --basis $BASIS --width 256 --height 256 \
    --pixel-samples 1 --texel-sampling fixed --texel-samples 1 --bounce-estimator paths \
    --bounces 1 --bounce-samples 32 --threads "$THREADS" --quiet -o "$t"
  "$BIN/relight" "$t" --env "$ENV" --quiet -o "$img"
  e=$(relrmse "$img" assets/refs/bunny_courtyard_onebounce.exr --mask assets/refs/bunny_mask.exr)
  s=$t.json
  echo "\"$MACHINE\",bunny_on_plane,256,$BASIS,1,32,$(json "$s" "d['statistics']['seconds']"),$(json "$s" "d['statistics']['rays_traced']"),$(json "$s" "d['statistics']['bounce_rays']"),$(json "$s" "round(d['statistics']['rays_per_second'])"),\"$(json "$s" "[round(x, 4) for x in d['statistics']['bounce_energy_fractions']]")\",$e (vs Mitsuba, masked)" >> "$CSV"
  echo "256x256 one bounce vs Mitsuba: rel RMSE $e" >&2
fi

# ---- rays/s and CPU time with and without skipping (vertex rows; rows are bit-identical) ----
BIN="$BIN" BENCH_THREADS="$THREADS" bench/bounces/skip.sh
column -s, -t < "$CSV" >&2 || true
