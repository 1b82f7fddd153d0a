# Sourced by bench/dtit/spots.sh and bench/dtit/spots_defaults.sh: the binaries, the references
# and how one light is judged, written once.
#   BIN      prebuilt binaries (default: build target/release)
#   rel      img-compare's relative RMSE inside the Cornell mask
#   spot_references   mc-render's references of the three spots, made when missing: REF_SPP full
#            (seed 1), REF_SPP/4 full (seed 2, for the reference's own noise), 1024 spp direct
#   light_refs L      for light L (point or a spot of bench/dtit/spots/): relight's `lights`
#            flags, the `full` and `direct` references, and the reference noise of the total
#            and the indirect, `nt` and `ni` (σ = rmse(a, b)/√5 for spots, 0 for Mitsuba's)
RES=${RES:-128}; REF_SPP=${REF_SPP:-4096}; THREADS=${THREADS:-2}
SCENE=assets/cornell/cornell_box.gltf; MASK=assets/refs/cornell_mask.exr
TMP=${TMP:-bench/results/tmp/dtit_spots}; mkdir -p "$TMP" bench/results
if [ -z "${BIN:-}" ]; then
  cargo build --quiet --release -p dtit-build -p relight -p mc-render -p img-compare --bins
  BIN=target/release
fi
rel() { "$BIN/img-compare" "$@" --mask $MASK --threads "$THREADS" | awk '{print $2}'; }
spot_references() {
  local L J
  for L in scene_spot steep_spot held_out_spot; do
    J=bench/dtit/spots/$L.json
    [ -f "$TMP/$L.full.exr" ] || "$BIN/mc-render" $SCENE --lights $J --width $RES --height $RES --spp $REF_SPP --max-depth -1 --seed 1 --threads "$THREADS" --quiet -o "$TMP/$L.full.exr"
    [ -f "$TMP/$L.full2.exr" ] || "$BIN/mc-render" $SCENE --lights $J --width $RES --height $RES --spp $((REF_SPP / 4)) --max-depth -1 --seed 2 --threads "$THREADS" --quiet -o "$TMP/$L.full2.exr"
    [ -f "$TMP/$L.direct.exr" ] || "$BIN/mc-render" $SCENE --lights $J --width $RES --height $RES --spp 1024 --max-depth 2 --seed 1 --threads "$THREADS" --quiet -o "$TMP/$L.direct.exr"
  done
}
light_refs() {
  if [ "$1" = point ]; then
    lights=(); full=assets/refs/cornell_point_full.exr; direct=assets/refs/cornell_point_direct.exr; nt=0; ni=0
  else
    lights=(--lights bench/dtit/spots/$1.json); full=$TMP/$1.full.exr; direct=$TMP/$1.direct.exr
    nt=$(python3 -c "print($(rel $TMP/$1.full2.exr $full) / 5 ** 0.5)")
    ni=$(python3 -c "print($(rel $TMP/$1.full2.exr $full --test-minus $direct --minus $direct) / 5 ** 0.5)")
  fi
}
