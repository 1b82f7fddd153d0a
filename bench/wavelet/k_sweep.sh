#!/usr/bin/env bash
# make bench (issue 6): Haar wavelets against spherical harmonics at equal coefficient counts on
# the default scene, under courtyard.exr and sunrise.exr (the sun map).
#
#   1. cube:R transport (raytrace-transport), the uncompressed reference relight (dense relight),
#      an mc-render reference (WL_SPP spp, direct lighting with shadows);
#   2. model sweep: wavelet-encode at several keep rules / quantisations: stored bytes,
#      compression ratio, added image error with every lighting term
#      → bench/results/wavelet_models.csv;
#   3. K sweep: the chosen model (WL_MODEL) relit with K ∈ WL_TERMS lighting terms under each
#      selection rule, and SH transport of order L = round(√K) (L² ≈ K coefficients): relative
#      L2 error (img-compare, relative RMSE inside assets/refs/bunny_mask.exr) against the
#      uncompressed cube relight and against mc-render, relight ms/frame (median of 16 frames,
#      the lighting rotated 22.5° per frame, so every frame re-projects it), model bytes
#      → bench/results/wavelet_k_sweep.csv;
#   4. the plot (bench/results/wavelet_k_sweep.svg), the image sheets
#      (bench/results/wavelet_sheet_<env>.png) and the floor checks (stdout).
#
# Rows: vertex rows (WL_ROWS=vertices, 6064 × 6R² f32 = 596 MB at cube:64, relit into a
# WL_RES² image through the camera) by default: 128×128 pixel rows are 3 channels per pixel,
# 49152 × 24576 f32 = 4.8 GB dense at cube:64, too much for the dense reference on this machine.
# Intermediate files are cached in bench/results/tmp/wavelet (delete them to recompute).
# Builds run niced by `make tools`; the timing runs here are not niced.
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${BIN:-target/release}
R=${WL_R:-64}
RES=${WL_RES:-128}
ROWS=${WL_ROWS:-vertices}
ENVS=${WL_ENVS:-"courtyard sunrise"}
TERMS=${WL_TERMS:-"10 20 50 100 200 500 1000"}
RULES=${WL_SELECT:-"magnitude area transport"}
THREADS=${WL_THREADS:-2}
SPP=${WL_SPP:-1024}
# SH transport cost grows with L² per ray: sh:22 took ~6 min of 2 shared cores for vertex rows,
# sh:32 (K=1000) would take ~4× that; raise WL_SH_MAX to 32 on a bigger machine.
SH_MAX=${WL_SH_MAX:-22}
# name:wavelet-encode flags, for the model sweep; WL_MODEL picks the one the K sweep uses.
MODELS=${WL_MODELS:-"e999:--keep-energy 0.999|e9995:--keep-energy 0.9995|e9999:--keep-energy 0.9999|e9995q12:--keep-energy 0.9995 --quantize 12|e9999q12:--keep-energy 0.9999 --quantize 12|e9999q8:--keep-energy 0.9999 --quantize 8|a9999q12:--keep-energy 0.9999 --weight area --quantize 12"}
MODEL=${WL_MODEL:-e9999q12}
SCENE=assets/bunny/bunny_on_plane.gltf
MASK=assets/refs/bunny_mask.exr
TMP=bench/results/tmp/wavelet
OUTDIR=bench/results
mkdir -p "$TMP"
IMG=(--width "$RES" --height "$RES")
[ "$ROWS" = pixels ] && PIXEL_FLAGS=(--width "$RES" --height "$RES" --pixel-samples 4) || PIXEL_FLAGS=()

log() { echo "wavelet bench: $*" >&2; }
relrmse() { "$BIN/img-compare" "$1" "$2" --mask "$MASK" | awk '{print $2}'; }
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2], {'d': d}))" "$1" "$2"; }
sh_order() { python3 -c "import sys; print(round(int(sys.argv[1]) ** 0.5))" "$1"; }
log "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); rows=$ROWS cube:$R, ${RES}², $THREADS relight threads"

# ---- 1. transports and references ---------------------------------------------------------
transport() { # basis file
  [ -f "$2" ] && return
  log "raytrace-transport $1 $ROWS"
  "$BIN/raytrace-transport" "$SCENE" --rows "$ROWS" --basis "$1" "${PIXEL_FLAGS[@]}" --texel-samples 1 \
    --threads "$(nproc)" --quiet -o "$2"
}
CUBE=$TMP/T_cube${R}_$ROWS.npy
transport "cube:$R" "$CUBE"
for e in $ENVS; do
  [ -f "$TMP/dense_$e.exr" ] || "$BIN/relight" "$CUBE" --env "assets/envmaps/$e.exr" "${IMG[@]}" --frames 16 \
    --threads "$THREADS" --quiet -o "$TMP/dense_$e.exr" --png "$TMP/dense_$e.png" --timings "$TMP/dense_$e.timings.json"
  if [ ! -f "$TMP/mc_$e.exr" ]; then
    log "mc-render $e $SPP spp"
    "$BIN/mc-render" "$SCENE" --env "assets/envmaps/$e.exr" "${IMG[@]}" --spp "$SPP" --max-depth 2 --seed 1 \
      --threads "$(nproc)" --quiet -o "$TMP/mc_$e.exr" --png "$TMP/mc_$e.png"
  fi
done

# ---- 2. model sweep -------------------------------------------------------------------------
MCSV=$OUTDIR/wavelet_models.csv
echo "model,flags,nnz_per_row,kept_energy,transport_rel_frobenius_error,dense_bytes,npz_bytes,compression_ratio,packed_bytes,packed_ratio,$(for e in $ENVS; do printf 'added_rel_err_%s,' "$e"; done | sed 's/,$//')" > "$MCSV"
IFS='|' read -ra model_specs <<< "$MODELS"
for spec in "${model_specs[@]}"; do
  name=${spec%%:*}; read -ra flags <<< "${spec#*:}"
  npz=$TMP/T_haar${R}_$name.npz
  [ -f "$npz" ] || { log "wavelet-encode $name"; "$BIN/wavelet-encode" "$CUBE" "${flags[@]}" --threads "$(nproc)" --quiet -o "$npz"; }
  errs=()
  for e in $ENVS; do
    "$BIN/relight" "$npz" --env "assets/envmaps/$e.exr" "${IMG[@]}" --threads "$THREADS" --quiet -o "$TMP/all_${name}_$e.exr"
    errs+=("$(relrmse "$TMP/all_${name}_$e.exr" "$TMP/dense_$e.exr")")
  done
  s=$npz.json
  echo "$name,${spec#*:},$(json "$s" "'%.1f,%.6f,%.4e,%d,%d,%.2f,%d,%.2f' % tuple(d['statistics'][k] for k in ['nnz_per_row','kept_energy_fraction','relative_frobenius_error','dense_f32_bytes','npz_bytes','compression_ratio','packed_bytes_estimate','packed_compression_ratio'])"),$(IFS=,; echo "${errs[*]}")" >> "$MCSV"
done
column -s, -t < "$MCSV" >&2

# ---- 3. K sweep -----------------------------------------------------------------------------
KCSV=$OUTDIR/wavelet_k_sweep.csv
echo "env,method,k,coefficients,rel_err_vs_cube,rel_err_vs_mc,projection_ms,synthesis_ms,total_ms,threads,model_bytes,dense_cube_bytes,compression_ratio" > "$KCSV"
HAAR=$TMP/T_haar${R}_$MODEL.npz
[ -f "$HAAR" ] || { echo "WL_MODEL=$MODEL is not in WL_MODELS" >&2; exit 2; }
dense_bytes=$(json "$HAAR.json" "int(d['statistics']['dense_f32_bytes'])")
haar_bytes=$(json "$HAAR.json" "d['statistics']['npz_bytes']")
point() { # env method k coefficients image timings model_bytes
  local t=$6
  echo "$1,$2,$3,$4,$(relrmse "$5" "$TMP/dense_$1.exr"),$(relrmse "$5" "$TMP/mc_$1.exr"),$(json "$t" "'%.3f,%.3f,%.3f,%d' % (d['median_ms']['projection'], d['median_ms']['synthesis'], d['median_ms']['total'], d['threads'])"),$7,$dense_bytes,$(python3 -c "print(f'{$dense_bytes/$7:.2f}')")" >> "$KCSV"
}
for e in $ENVS; do
  for k in $TERMS; do
    for rule in $RULES; do
      out=$TMP/haar_${e}_K${k}_$rule
      "$BIN/relight" "$HAAR" --env "assets/envmaps/$e.exr" "${IMG[@]}" --terms "$k" --select "$rule" --frames 16 \
        --threads "$THREADS" --quiet -o "$out.exr" --png "$out.png" --timings "$out.timings.json"
      point "$e" "haar-$rule" "$k" "$k" "$out.exr" "$out.timings.json" "$haar_bytes"
    done
    l=$(sh_order "$k")
    if [ "$l" -gt "$SH_MAX" ]; then log "SH order $l (K=$k) skipped: above WL_SH_MAX=$SH_MAX"; continue; fi
    sh=$TMP/T_sh${l}_$ROWS.npy
    transport "sh:$l" "$sh"
    out=$TMP/sh_${e}_L$l
    "$BIN/relight" "$sh" --env "assets/envmaps/$e.exr" "${IMG[@]}" --frames 16 --threads "$THREADS" --quiet \
      -o "$out.exr" --png "$out.png" --timings "$out.timings.json"
    point "$e" sh "$k" $((l * l)) "$out.exr" "$out.timings.json" "$(( $(stat -c %s "$sh") ))"
  done
  point "$e" dense-cube "$((6 * R * R))" "$((6 * R * R))" "$TMP/dense_$e.exr" "$TMP/dense_$e.timings.json" "$dense_bytes"
done
column -s, -t < "$KCSV" >&2

# ---- 4. plot, image sheets, floors ----------------------------------------------------------
python3 bench/wavelet/k_sweep_plot.py "$KCSV" "$OUTDIR/wavelet_k_sweep.svg"
for e in $ENVS; do
  python3 bench/wavelet/image_sheet.py --tmp "$TMP" --env "$e" --order10 10 -o "$OUTDIR/wavelet_sheet_$e.png"
done
python3 bench/wavelet/floors.py "$KCSV" "$MCSV" --model "$MODEL"
