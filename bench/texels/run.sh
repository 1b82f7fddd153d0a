#!/usr/bin/env bash
# Anti-aliased texel visibility (issue 14): direct light of cube:R pixel rows (--bounces 0)
# under maps with small bright sources, fixed vs adaptive texel sampling, against mc-render
# references (--max-depth 2, direct only). Prints one line per (map, config):
#   map config cpu_s(user+sys of raytrace-transport) transport_rays texels_refined rel_rmse
# Usage: bench/texels/run.sh OUTDIR WIDTH "MAP..." "CONFIG..." [SCENE] [MASK] [REFS_DIR]
#   CONFIG: fixed:N | adaptive:N (texel sampling and --texel-samples), optionally +px:S for
#   --pixel-samples S (default 4) and +cube:R (default 32).
# References REFS_DIR/ref_<map>_s0.exr must exist (any resolution that is a multiple of WIDTH;
# img-compare box-reduces it).
set -euo pipefail
out=$1 width=$2 maps=$3 configs=$4
scene=${5:-assets/bunny/bunny_on_plane.gltf}
mask=${6:-assets/refs/bunny_mask.exr}
refs=${7:-$out/refs}
bin=${RELUME_BIN_DIR:-target/ci}
threads=${THREADS:-2}
mkdir -p "$out"
map_path() {
  case $1 in
    courtyard|sunrise) echo "assets/envmaps/$1.exr" ;;
    *) echo "bench/results/tmp/maps/$1.exr" ;;
  esac
}
for map in $maps; do
  env=$(map_path "$map")
  for config in $configs; do
    mode=${config%%:*} rest=${config#*:}
    samples=${rest%%+*}
    px=4 cube=32
    case $config in *+px:*) px=${config##*+px:}; px=${px%%+*} ;; esac
    case $config in *+cube:*) cube=${config##*+cube:}; cube=${cube%%+*} ;; esac
    tag="${map}_${config//[:+]/_}_w$width"
    side="$out/$tag.T.json"
    /usr/bin/time -f '%U %S' -o "$out/$tag.time" \
      "$bin/raytrace-transport" "$scene" --rows pixels --basis "cube:$cube" --width "$width" \
      --pixel-samples "$px" --texel-sampling "$mode" --texel-samples "$samples" --bounces 0 \
      --threads "$threads" --quiet -o - --sidecar "$side" |
      "$bin/relight" - --sidecar "$side" --env "$env" --threads "$threads" --quiet -o "$out/$tag.relit.exr"
    "$bin/img-compare" "$out/$tag.relit.exr" "$refs/ref_${map}_s0.exr" --mask "$mask" --quiet \
      --json "$out/$tag.cmp.json"
    python3 - "$map" "$config" "$out/$tag.time" "$side" "$out/$tag.cmp.json" <<'PY'
import json, sys
map_, config, time_f, side, cmp_f = sys.argv[1:]
u, s = open(time_f).read().split()[-2:]
st = json.load(open(side))["statistics"]
c = json.load(open(cmp_f))
rel = c.get("rel_rmse", c.get("relative_rmse"))
print(f"{map_:16s} {config:18s} cpu {float(u)+float(s):7.2f} s  rays {st['transport_rays']:>11d}  "
      f"refined {st.get('texels_refined', 0):>9d}  rel_rmse {100*rel:.3f} %")
PY
  done
done
