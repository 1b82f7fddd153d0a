#!/usr/bin/env bash
# Glossy fixed-view transport bench: the cost of glossy versus Lambertian pixel rows (skip rule 5:
# Lambertian hits do no glossy work), texel strata versus MIS with BRDF samples, with and
# without bounces, the error against mc-render's GGX path tracer, and the MIS sweep behind
# `--brdf-sampling auto`. Raw rows: bench/results/glossy.csv, bench/results/glossy_mis_sweep.csv.
#
#   BIN (default target/release)    where the tools are
#   BENCH_RES (default 64)          pixel rows / reference resolution
#   BENCH_REF_SPP (default 1024)    mc-render reference samples per pixel (0: no reference)
#
# The glossy scene is assets/bunny/bunny_on_plane.gltf with the bunny made a rough metal
# (roughness 0.3, metallic 1) and the plane a glossy dielectric (roughness 0.2, metallic 0);
# its glTF is written under bench/results/tmp/glossy, pointing at the original buffer.
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${BIN:-target/release}
RES=${BENCH_RES:-64}
REF_SPP=${BENCH_REF_SPP:-1024}
THREADS=${BENCH_THREADS:-$(nproc)}
LAMBERT=assets/bunny/bunny_on_plane.gltf
ENV=assets/envmaps/courtyard.exr
TMP=bench/results/tmp/glossy
CSV=bench/results/glossy.csv
SWEEP=bench/results/glossy_mis_sweep.csv
BASIS=${BENCH_BASIS:-sh:8}
mkdir -p "$TMP"
GLOSSY=$TMP/bunny_glossy.gltf
python3 - "$LAMBERT" "$GLOSSY" <<'EOF'
import json, os, sys
src, dst = sys.argv[1], sys.argv[2]
g = json.load(open(src))
for m in g["materials"]:
    pbr = m.setdefault("pbrMetallicRoughness", {})
    if m["name"] == "bunny_mat":
        pbr["roughnessFactor"], pbr["metallicFactor"] = 0.3, 1.0
    elif m["name"] == "plane_mat":
        pbr["roughnessFactor"], pbr["metallicFactor"] = 0.2, 0.0
for b in g["buffers"]:
    b["uri"] = os.path.relpath(os.path.join(os.path.dirname(src), b["uri"]), os.path.dirname(dst))
json.dump(g, open(dst, "w"), indent=1)
EOF
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2], {}, {'d': d}))" "$1" "$2"; }
relrmse() { "$BIN/img-compare" "$@" | awk '/rel_rmse/ {for (i = 1; i <= NF; i++) if ($i ~ /rel_rmse/) {v = $(i + 1); sub(/^[=:]/, "", v); print v; exit}}'; }
MACHINE="$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "machine: $MACHINE, threads $THREADS" >&2

stat_cols="seconds rays_traced rays_per_second diffuse_hits glossy_hits mis_hits diffuse_samples glossy_samples brdf_samples brdf_rays glossy_bounce_vertices"
echo "machine,scene,basis,res,bounces,brdf_sampling,rows_per_s,$(echo $stat_cols | tr ' ' ,),rel_rmse_vs_mc" > "$CSV"
for bounces in 0 1; do
  depth=$((bounces + 2))
  for scene in "$LAMBERT" "$GLOSSY"; do
    name=$(basename "$scene" .gltf)
    ref=$TMP/mc_${name}_d${depth}_${RES}.exr
    if [ "$REF_SPP" != 0 ] && [ ! -f "$ref" ]; then
      echo "reference: mc-render $name --max-depth $depth, $REF_SPP spp ..." >&2
      "$BIN/mc-render" "$scene" --env "$ENV" --width "$RES" --height "$RES" --spp "$REF_SPP" \
        --max-depth "$depth" --seed 1 --threads "$THREADS" --quiet -o "$ref"
    fi
    modes="auto"; [ "$scene" = "$GLOSSY" ] && modes="texels auto mis"
    for mode in $modes; do
      t=$TMP/T_${name}_b${bounces}_${mode}.npy img=$TMP/relit_${name}_b${bounces}_${mode}.exr
      "$BIN/raytrace-transport" "$scene" --rows pixels --basis "$BASIS" --width "$RES" --height "$RES" \
        --pixel-samples 2 --texel-samples 1 --bounces "$bounces" --bounce-samples 64 \
        --brdf-sampling "$mode" --threads "$THREADS" --quiet -o "$t"
      e=""
      if [ -f "$ref" ]; then
        "$BIN/relight" "$t" --env "$ENV" --quiet -o "$img"
        e=$(relrmse "$img" "$ref" --mask assets/refs/bunny_mask.exr)
      fi
      s=$t.json
      row="\"$MACHINE\",$name,$BASIS,$RES,$bounces,$mode,$(json "$s" "round(d['statistics']['outputs'] / d['statistics']['seconds'])")"
      for c in $stat_cols; do row="$row,$(json "$s" "d['statistics']['$c']")"; done
      echo "$row,$e" >> "$CSV"
      echo "$name bounces $bounces $mode: $(json "$s" "round(d['statistics']['seconds'], 2)") s, rel RMSE ${e:-n/a}" >&2
    done
  done
done

# Where MIS pays (one glossy pixel against a converged row; see the example's docs).
if [ -x "$BIN/examples/mis_sweep" ]; then
  "$BIN/examples/mis_sweep" "$ENV" > "$SWEEP"
else
  cargo run --profile "$(basename "$BIN")" -q -p raytrace-transport --example mis_sweep -- "$ENV" > "$SWEEP"
fi
column -s, -t < "$CSV" >&2 || true
