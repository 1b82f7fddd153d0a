#!/usr/bin/env bash
# loo.sh [T.npy] [OUT.csv]: does a Haar row selection generalise to maps it was not built from?
# Issue 14's goal "≤ 1024 of 24576 kept per row at ≤ 1 % added rendered error over ≥ 10 maps",
# measured out of sample on a dense cube:64 pixel transport (default: made here with
#   raytrace-transport assets/bunny/bunny_on_plane.gltf --rows pixels --basis cube:64
#   --width 64 --pixel-samples 1 --texel-samples 1):
#
#   - leave-one-out over the ten maps of ALL_MAPS (make maps, or MAPS_DIR): for every map, the
#     prior of the map-dependent selections is built from the other nine and the added rendered
#     error is measured on the tenth (all ten folds);
#   - two maps no fold ever sees, made here by bench/wavelet/heldout_maps.py (dawn: a 1° sun 3°
#     up at a new azimuth; lamp_room: five tiny lamps at new places), scored with the prior of
#     all ten.
#
# Added rendered error = img-compare rel_rmse (RMSE / mean) of the relit image with the kept
# coefficients (relight, every lighting term) against the relit image of the dense rows, as in
# rendered_error.sh. Map-free selections (magnitude) are encoded once. Every encoding keeps
# 1024 per row (--keep-top) or 1024 per row on average (--keep-mean).
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${BIN:-target/ci}
maps_dir=${MAPS_DIR:-bench/results/tmp/maps}
tmp=${LOO_TMP:-bench/results/tmp/haar_loo}
in=${1:-$tmp/T.npy}
csv=${2:-$tmp/loo.csv}
K=${LOO_KEEP:-1024}
mkdir -p "$tmp" "$(dirname "$csv")"
all=(assets/envmaps/courtyard.exr assets/envmaps/sunrise.exr "$maps_dir"/{interior_lamps,interior_window,night_lamps,sun_sky,sunset,studio,overcast,ring_lights}.exr)
for m in "${all[@]}"; do [ -f "$m" ] || { echo "loo.sh: $m missing (make maps)" >&2; exit 2; }; done
python3 bench/wavelet/heldout_maps.py "$maps_dir"
new=("$maps_dir"/dawn.hdr "$maps_dir"/lamp_room.hdr)
[ -f "$in" ] || "$bin/raytrace-transport" assets/bunny/bunny_on_plane.gltf --rows pixels --basis cube:64 --width 64 \
  --pixel-samples 1 --texel-samples 1 --quiet -o "$in"
name() { local b; b=$(basename "$1"); echo "${b%.*}"; }
for m in "${all[@]}" "${new[@]}"; do
  [ -f "$tmp/dense_$(name "$m").exr" ] || "$bin/relight" "$in" --env "$m" -o "$tmp/dense_$(name "$m").exr" --quiet
done
# method name → flags; "prior" methods add --lighting for the nine (or all ten) maps.
declare -A flags=(
  [magnitude_top]="--keep-top $K"
  [magnitude_mean]="--keep-mean $K"
  [coefficient_prior_top]="--keep-top $K --weight lighting"
  [level_prior_top]="--keep-top $K --weight lighting --lighting-pool level"
  [level_prior_mean]="--keep-mean $K --weight lighting --lighting-pool level"
  [rotation_prior_mean]="--keep-mean $K --weight lighting --lighting-rotations 8"
)
methods=${LOO_METHODS:-"magnitude_top magnitude_mean coefficient_prior_top level_prior_top level_prior_mean"}
# LOO_APPEND=1 adds methods to an existing CSV (e.g. LOO_METHODS=rotation_prior_mean, slow).
[ "${LOO_APPEND:-0}" = 1 ] && [ -f "$csv" ] || echo "method,map,fold,prior_maps,kept_per_row,encode_cpu_s,added_rel_rmse" > "$csv"
score() { # model map → rel_rmse
  "$bin/relight" "$1" --env "$2" -o "$tmp/r.exr" --quiet
  "$bin/img-compare" "$tmp/r.exr" "$tmp/dense_$(name "$2").exr" | awk '{print $2}'
}
encode() { # out flags... → "kept cpu"
  local out=$1; shift
  local cpu
  cpu=$( { /usr/bin/time -f '%U %S' "$bin/wavelet-encode" "$in" "$@" -o "$out" --quiet; } 2>&1 | tail -1 | awk '{print $1 + $2}')
  echo "$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['statistics']['nnz_per_row'])" "$out.json") $cpu"
}
for method in $methods; do
  read -ra f <<< "${flags[$method]}"
  if [[ $method != *prior* ]]; then
    read -r kept cpu < <(encode "$tmp/$method.npz" "${f[@]}")
    for m in "${all[@]}" "${new[@]}"; do
      echo "$method,$(name "$m"),map-free,0,$kept,$cpu,$(score "$tmp/$method.npz" "$m")" >> "$csv"
    done
    continue
  fi
  for held in "${all[@]}" ""; do
    l=(); for m in "${all[@]}"; do [ "$m" = "$held" ] || l+=(--lighting "$m"); done
    out=$tmp/${method}_${held:+no_}$(name "${held:-all}").npz
    read -r kept cpu < <(encode "$out" "${f[@]}" "${l[@]}")
    if [ -n "$held" ]; then
      echo "$method,$(name "$held"),held-out,9,$kept,$cpu,$(score "$out" "$held")" >> "$csv"
    else
      for m in "${new[@]}"; do echo "$method,$(name "$m"),never-seen,10,$kept,$cpu,$(score "$out" "$m")" >> "$csv"; done
    fi
  done
done
python3 bench/wavelet/loo_table.py "$csv"
