#!/usr/bin/env bash
# Where packets start to pay (issue 12; trace::accel::PACKET_MIN_TRIANGLES and PACKET_MIN_RAYS):
# relume's per-ray and packet traversals, and Embree 4 where embreex is installed, on the same
# rays over fields of bunnies of increasing size (trace/examples/large_scene.rs), one thread.
# Texel rows (pixel × cube:32, ~3000 rays a row) on every size; vertex rows (256 rays) and gather
# rows (~500) on the 121 k and 430 k fields. Writes bench/results/packet_threshold.csv (the
# columns of bench/results/rays.csv after a `scene` column). A few minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
TMP=${TMP:-bench/results/tmp/threshold}; mkdir -p "$TMP" bench/results
CSV=${CSV:-bench/results/packet_threshold.csv}
cargo build --quiet --release -p relume-trace --example large_scene --example bench_rays
embree=$(python3 -c "import embreex, numpy" 2>/dev/null && echo yes || echo no)
echo "# $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg)" > "$CSV"
echo "scene,triangles,set,tracer,threads,clock,rays,rows,seconds,rays_per_s,rows_per_s,occluded" >> "$CSV"
for size in "s33k:--grid 2 --tall 0 --levels 0" "s55k:--grid 3 --tall 1 --levels 0" "s85k:--grid 4 --tall 2 --levels 0" \
  "s121k:--levels 0" "s430k:--levels 1"; do
  name=${size%%:*}; read -r -a flags <<< "${size#*:}"
  target/release/examples/large_scene --out "$TMP/$name" "${flags[@]}" > "$TMP/$name.log"
  scene=$TMP/$name/large_scene.gltf
  tris=$(sed -n 's/^triangles \([0-9]*\).*/\1/p' "$TMP/$name.log")
  sets=(texels); case $name in s121k|s430k) sets+=(vertices gathers) ;; esac
  for set in "${sets[@]}"; do
    extra=(); [ "$set" = texels ] && extra=(--width 48 --cube 32)
    target/release/examples/bench_rays "$TMP/rays" --set "$set" --scene "$scene" --rounds 3 --threads 1 "${extra[@]}" \
      | tail -n +2 | sed "s/^/$name,$tris,/" >> "$CSV"
    if [ "$set" = texels ] && [ "$embree" = yes ]; then
      rows=$(grep "^$name,$tris,texels,relume-bvh4,1,cpu," "$CSV" | cut -d, -f8)
      python3 bench/rays/embree_rays.py "$TMP/rays" --set texels --rows "$rows" --rounds 3 | grep -v '^#' | tail -n +2 \
        | sed "s/^/$name,$tris,/" >> "$CSV"
    fi
    rm -rf "$TMP/rays"
  done
done
echo "wrote $CSV" >&2
grep -E ',(relume-bvh4|relume-packet|embree),1,cpu,' "$CSV" | cut -d, -f1,3,4,10 | column -s, -t
