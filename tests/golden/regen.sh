#!/usr/bin/env bash
# Regenerates the per-stage golden files that tests/stages.rs compares against. Run it only
# when a stage's output is meant to change, and say why in the commit (the diff of each stage's
# figures belongs in the message). Each stage reads the previous stage's *golden* output, so a
# regression in one stage is caught at that stage and does not cascade.
#
#   BIN=target/ci tests/golden/regen.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${BIN:-target/ci}
G=tests/golden
S=assets/bunny/bunny_on_plane.gltf
E=assets/envmaps/courtyard.exr
"$BIN/raytrace-transport" $S --rows vertices --basis sh:3 --texel-samples 1 --seed 0 --quiet -o $G/transport_sh3_vertices.npy
"$BIN/raytrace-transport" $S --rows pixels --basis cube:4 --width 16 --height 16 --pixel-samples 4 --texel-samples 1 --seed 0 --quiet -o $G/transport_cube4_pixels.npy
"$BIN/relight" $G/transport_cube4_pixels.npy --env $E --quiet -o $G/relight_cube4_pixels.exr
"$BIN/relight" $G/transport_sh3_vertices.npy --env $E --width 32 --height 32 --pixel-samples 4 --quiet -o $G/relight_sh3_vertices.exr
"$BIN/mc-render" $S --env $E --width 32 --height 32 --spp 16 --max-depth 2 --seed 3 --quiet -o $G/mc_render_32.exr
# Sidecars record absolute paths and timings: keep only the files the tests read.
rm -f $G/*.exr.json
ls -l $G
