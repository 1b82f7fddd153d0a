#!/usr/bin/env bash
# make bench (first light): precompute time, rays/s per core, relight ms/frame, peak memory and
# relative RMSE against mc-render for cube:16/32/64 and SH orders 3–20 on the default scene;
# and how long mc-render needs for the same error. Raw rows: bench/results/first-light.csv,
# table on stdout (bench/first_light_table.py). Everything runs side by side in this one run.
#
#   BENCH_RES (default 128)      image resolution of the pixel rows and renders
#   BENCH_SH  (default "3 … 20") SH orders
#   BENCH_CUBE (default "16 32 64")
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release}
RES=${BENCH_RES:-128}
SH_ORDERS=${BENCH_SH:-"3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20"}
CUBES=${BENCH_CUBE:-"16 32 64"}
THREADS=${BENCH_THREADS:-$(nproc)}
SCENE=assets/bunny/bunny_on_plane.gltf
ENV=assets/envmaps/courtyard.exr
MASK=assets/refs/bunny_mask.exr
MITSUBA=assets/refs/bunny_courtyard_direct.exr
TMP=bench/results/tmp/first-light
CSV=bench/results/first-light.csv
mkdir -p "$TMP"
command -v /usr/bin/time >/dev/null || { echo "bench needs GNU time: apt-get install -y time" >&2; exit 2; }

# peak RSS (MB) and wall seconds of a command: "SECONDS MB"
measure() {
  local log=$TMP/time.log
  /usr/bin/time -f '%e %M' -o "$log" "$@" >/dev/null
  awk '{printf "%s %.1f\n", $1, $2/1024}' "$log"
}
relrmse() { "$BIN/img-compare" "$1" "$2" --mask "$MASK" | awk '{print $2}'; }
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2], {}, {'d': d}))" "$1" "$2"; }

echo "machine: $(nproc) cores, $(awk '/MemTotal/{printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)" >&2

# Ground truth for the error columns: a long mc-render (independent of the transport code).
REF=$TMP/mc_ref_$RES.exr
if [ ! -f "$REF" ]; then
  echo "reference: mc-render 4096 spp ..." >&2
  "$BIN/mc-render" "$SCENE" --env "$ENV" --width "$RES" --height "$RES" --spp 4096 --seed 1 \
    --threads "$THREADS" --quiet -o "$REF"
fi

echo "kind,param,res,threads,spp,precompute_s,precompute_peak_mb,rays,rays_per_s_per_core,relight_proj_ms,relight_synth_ms,relight_total_ms,relight_peak_mb,rel_rmse_vs_mc,rel_rmse_vs_mitsuba,matrix_mb" > "$CSV"

# mc-render convergence: time and error per spp (for "time to the same error").
for spp in 1 2 4 8 16 32 64 128 256; do
  out=$TMP/mc_$spp.exr
  read -r secs mb < <(measure "$BIN/mc-render" "$SCENE" --env "$ENV" --width "$RES" --height "$RES" \
    --spp "$spp" --seed 99 --threads "$THREADS" --quiet -o "$out")
  e=$(relrmse "$out" "$REF"); em=$(relrmse "$out" "$MITSUBA")
  echo "mc-render,,$RES,$THREADS,$spp,$secs,$mb,,,,,,,$e,$em," >> "$CSV"
  echo "mc-render $spp spp: $secs s, rel RMSE $e" >&2
done

prt() { # prt KIND PARAM BASIS
  local kind=$1 param=$2 basis=$3 t=$TMP/T.npy img=$TMP/relit.exr
  read -r psecs pmb < <(measure "$BIN/raytrace-transport" "$SCENE" --rows pixels --basis "$basis" \
    --width "$RES" --height "$RES" --pixel-samples 4 --texel-samples 1 --threads "$THREADS" --quiet -o "$t")
  local rays rps
  rays=$(json "$t.json" "d['statistics']['rays_traced']")
  rps=$(json "$t.json" "d['statistics']['rays_traced'] / d['statistics']['seconds'] / $THREADS")
  read -r rsecs rmb < <(measure "$BIN/relight" "$t" --env "$ENV" --frames 32 --threads "$THREADS" \
    --quiet -o "$img" --timings "$TMP/timings.json")
  local proj synth total
  proj=$(json "$TMP/timings.json" "d['median_ms']['projection']")
  synth=$(json "$TMP/timings.json" "d['median_ms']['synthesis']")
  total=$(json "$TMP/timings.json" "d['median_ms']['total']")
  local e em mbytes
  e=$(relrmse "$img" "$REF"); em=$(relrmse "$img" "$MITSUBA")
  mbytes=$(stat -c %s "$t" | awk '{printf "%.1f", $1/1048576}')
  echo "$kind,$param,$RES,$THREADS,,$psecs,$pmb,$rays,$rps,$proj,$synth,$total,$rmb,$e,$em,$mbytes" >> "$CSV"
  echo "$basis: precompute $psecs s, relight $total ms/frame, rel RMSE $e" >&2
  rm -f "$t"
}

for r in $CUBES; do prt cube "$r" "cube:$r"; done
for l in $SH_ORDERS; do prt sh "$l" "sh:$l"; done

python3 bench/first_light_table.py "$CSV"
