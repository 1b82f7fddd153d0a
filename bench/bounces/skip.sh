#!/usr/bin/env bash
# Skip rule "no visibility rays where nothing can occlude": rays/s, wall and CPU seconds with
# and without skipping (`--no-skip`), side by side in one run, on the default scene and on a
# convex-ish one (the bunny alone), vertex rows on cube:16, 0 and 1 bounces. Rows must be
# byte-identical either way (column `identical`). Each configuration runs BENCH_REPEATS times,
# alternating skip/no-skip, and the CSV keeps the median CPU time (user + sys, /usr/bin/time)
# of each: on a shared machine wall time follows the load, CPU time much less.
#
#   BIN (default target/release)   BENCH_THREADS (default: nproc)   BENCH_REPEATS (default 3)
#
# Writes bench/results/bounces_skip.csv (one row per scene, bounces and skip setting; the
# no-skip row carries the speed-up of skipping in CPU time).
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${BIN:-target/release}
THREADS=${BENCH_THREADS:-$(nproc)}
REPEATS=${BENCH_REPEATS:-3}
TMP=bench/results/tmp/bounces_skip
CSV=bench/results/bounces_skip.csv
mkdir -p "$TMP"
MACHINE="$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "machine: $MACHINE, threads $THREADS, $REPEATS repeats" >&2
stat() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['statistics'][sys.argv[2]])" "$1" "$2"; }
median() { tr ' ' '\n' | sort -g | awk '{v[NR] = $1} END {print v[int((NR + 1) / 2)]}'; }

echo "machine,scene,bounces,skip,cpu_s,wall_s,rays_traced,visibility_rays,rays_skipped_unoccludable,skipped_percent,rays_skipped_below_horizon,bounce_rays,bounce_rays_skipped,points_without_occluders,points_occludable_everywhere,rays_per_cpu_s,cpu_speedup_of_skip,identical" > "$CSV"
for scene in assets/bunny/bunny_on_plane.gltf assets/bunny/bunny.obj; do
  for bounces in 0 1; do
    declare -A cpu=() wall=()
    for ((i = 0; i < REPEATS; i++)); do
      for skip in yes no; do
        flag=""; [ "$skip" = no ] && flag="--no-skip"
        /usr/bin/time -f "%U %S %e" -o "$TMP/time" nice -n 10 "$BIN/raytrace-transport" "$scene" \
          --rows vertices --basis cube:16 --texel-samples 1 --bounces "$bounces" --bounce-samples 64 \
          --threads "$THREADS" --quiet $flag -o "$TMP/V_$skip.npy"
        read -r user sys elapsed < "$TMP/time"
        cpu[$skip]="${cpu[$skip]:-} $(echo "$user $sys" | awk '{print $1 + $2}')"
        wall[$skip]="${wall[$skip]:-} $elapsed"
      done
    done
    same=$(cmp -s "$TMP/V_yes.npy" "$TMP/V_no.npy" && echo yes || echo NO)
    cpu_yes=$(echo ${cpu[yes]} | median) cpu_no=$(echo ${cpu[no]} | median)
    for skip in yes no; do
      s=$TMP/V_$skip.npy.json
      c=$(echo ${cpu[$skip]} | median) w=$(echo ${wall[$skip]} | median)
      rays=$(stat "$s" rays_traced) vis=$(stat "$s" transport_rays) unocc=$(stat "$s" rays_skipped_unoccludable)
      pct=$(awk -v u="$unocc" -v v="$vis" 'BEGIN {printf "%.1f", 100 * u / (u + v)}')
      speedup=""; [ "$skip" = no ] && speedup=$(awk -v a="$cpu_no" -v b="$cpu_yes" 'BEGIN {printf "%.3f", a / b}')
      echo "\"$MACHINE\",$(basename "$scene"),$bounces,$skip,$c,$w,$rays,$vis,$unocc,$pct,$(stat "$s" rays_skipped_below_horizon),$(stat "$s" bounce_rays),$(stat "$s" bounce_rays_skipped),$(stat "$s" points_without_occluders),$(stat "$s" points_occludable_everywhere),$(awk -v r="$rays" -v c="$c" 'BEGIN {printf "%d", r / c}'),$speedup,$([ "$skip" = no ] && echo "$same")" >> "$CSV"
    done
    echo "$(basename "$scene") bounces $bounces: CPU $cpu_yes s skipping, $cpu_no s not (×$(awk -v a="$cpu_no" -v b="$cpu_yes" 'BEGIN {printf "%.3f", a / b}')), identical: $same" >&2
    unset cpu wall
  done
done
column -s, -t < "$CSV" >&2 || true
