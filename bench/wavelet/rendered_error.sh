#!/usr/bin/env bash
# rendered_error.sh T.npy OUT.csv: issue 14's "Haar rows judged by rendered error" on a dense
# cube:64 pixel transport T.npy (raytrace-transport assets/bunny/bunny_on_plane.gltf --rows
# pixels --basis cube:64 --width 64 --pixel-samples 1 -o T.npy). For each encoding below, the
# added rendered error on all ten maps of ALL_MAPS (make maps first): relit with the kept
# coefficients vs relit with the dense T.npy, relative RMSE (img-compare), plus the bytes on
# disk and the encode CPU time (user+sys; the machine may be shared).
#
# Encodings (all --keep-top 1024 of 24576): magnitude f32; magnitude 8-bit packed (per-face-level
# steps); lighting prior pooled per level over the TRAIN maps, 8-bit packed; the same prior per
# coefficient over all ten maps (in-sample), 8-bit packed. Held out of TRAIN: sunrise,
# interior_window, sunset, ring_lights.
set -euo pipefail
in=$1; csv=$2
bin=${BIN:-target/ci}
maps_dir=${MAPS_DIR:-bench/results/tmp/maps}
all=(assets/envmaps/courtyard.exr assets/envmaps/sunrise.exr "$maps_dir"/{interior_lamps,interior_window,night_lamps,sun_sky,sunset,studio,overcast,ring_lights}.exr)
train=(assets/envmaps/courtyard.exr "$maps_dir"/{interior_lamps,night_lamps,sun_sky,studio,overcast}.exr)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
flags() { local f=(); for m in "$@"; do f+=(--lighting "$m"); done; echo "${f[@]}"; }
declare -A enc=(
  [magnitude_f32]=""
  [magnitude_q8]="--quantize 8 --quantize-scale face-level --packed"
  [level_train_q8]="--weight lighting --lighting-pool level $(flags "${train[@]}") --quantize 8 --quantize-scale face-level --packed"
  [coefficient_all_q8]="--weight lighting $(flags "${all[@]}") --quantize 8 --quantize-scale face-level --packed"
)
for m in "${all[@]}"; do
  "$bin/relight" "$in" --env "$m" -o "$tmp/dense_$(basename "$m" .exr).exr" --quiet
done
echo "encoding,map,held_out,kept_per_row,npz_bytes,dense_bytes,ratio,encode_cpu_s,added_rel_rmse" > "$csv"
for name in magnitude_f32 magnitude_q8 level_train_q8 coefficient_all_q8; do
  # shellcheck disable=SC2086
  cpu=$( { /usr/bin/time -f '%U %S' "$bin/wavelet-encode" "$in" --keep-top 1024 ${enc[$name]} -o "$tmp/$name.npz" --quiet; } 2>&1 | tail -1 | awk '{print $1 + $2}')
  read -r kept bytes dense < <(python3 -c "import json,sys; s=json.load(open(sys.argv[1]))['statistics']; print(s['nnz_per_row'], s['npz_bytes'], int(s['dense_f32_bytes']))" "$tmp/$name.npz.json")
  for m in "${all[@]}"; do
    n=$(basename "$m" .exr)
    held=yes; for t in "${train[@]}"; do [ "$t" = "$m" ] && held=no; done
    [ "$name" = coefficient_all_q8 ] && held=no
    "$bin/relight" "$tmp/$name.npz" --env "$m" -o "$tmp/r.exr" --quiet
    "$bin/img-compare" "$tmp/r.exr" "$tmp/dense_$n.exr" --json "$tmp/c.json" --quiet
    err=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['rel_rmse'])" "$tmp/c.json")
    echo "$name,$n,$held,$kept,$bytes,$dense,$(python3 -c "print(round($dense/$bytes,1))"),$cpu,$err" >> "$csv"
  done
done
column -s, -t < "$csv"
