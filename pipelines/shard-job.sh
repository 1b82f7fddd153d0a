#!/usr/bin/env bash
# shard-job.sh: the one description of a sharded transport precompute. pipelines/shards.mk
# (`make -j`) and pipelines/slurm/*.sbatch (a job array and its dependent merge) both call it,
# so a laptop and a cluster run the same commands on the same files.
#
#   shard-job.sh describe          print a job file from the SH_* variables of the environment
#                                  (defaults below); the other commands read such a file
#   shard-job.sh JOB shard I       compute shard I of the job's K (raytrace-transport --shard I/K)
#   shard-job.sh JOB merge         join the K shards into the whole output (shard-merge)
#   shard-job.sh JOB whole         the unsharded run, for comparison (into SH_DIR/whole/)
#   shard-job.sh JOB path I        the file shard I writes ("merged", "whole": those outputs)
#   shard-job.sh JOB done I        exit 0 when shard I is complete (data and sidecar present,
#                                  newer than JOB)
#   shard-job.sh JOB count         K
#
# A job file is shell assignments (printf %q), absolute paths only, so that a Slurm task started
# in another directory, or requeued hours later, runs exactly the submitted job. The tools write
# each output atomically (formats::atomic: data and sidecar renamed into place together), so a
# killed, requeued or duplicated shard never leaves half a file; `done` only has to look for
# both files.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(dirname "$here")

# What a job is made of, with the defaults of `make shards`.
describe() {
  local scene=${SH_SCENE:-$repo/assets/bunny/bunny_on_plane.gltf}
  local rows=${SH_ROWS:-pixels} basis=${SH_BASIS:-cube:16} shards=${SH_SHARDS:-8}
  [[ $shards =~ ^[1-9][0-9]*$ ]] || { echo "shard-job.sh: SH_SHARDS='$shards': expected a count ≥ 1" >&2; exit 2; }
  [[ -f $scene ]] || { echo "shard-job.sh: SH_SCENE '$scene': no such file" >&2; exit 2; }
  local stem
  stem=$(basename "${scene%.*}")
  local dir=${SH_DIR:-$repo/out/shards/$stem-$rows-${basis//:/}-k$shards}
  local name=${SH_NAME:-T_${basis//:/}_$rows}
  abs() { if [[ $1 = /* ]]; then echo "$1"; else echo "$PWD/$1"; fi; }
  local var
  for var in \
    "SH_BIN=$(abs "${SH_BIN:-$repo/target/release}")" \
    "SH_SCENE=$(abs "$scene")" \
    "SH_ROWS=$rows" \
    "SH_BASIS=$basis" \
    "SH_WIDTH=${SH_WIDTH:-128}" \
    "SH_HEIGHT=${SH_HEIGHT:-}" \
    "SH_PIXEL_SAMPLES=${SH_PIXEL_SAMPLES:-4}" \
    "SH_TEXEL_SAMPLES=${SH_TEXEL_SAMPLES:-1}" \
    "SH_BOUNCES=${SH_BOUNCES:-0}" \
    "SH_SEED=${SH_SEED:-0}" \
    "SH_THREADS=${SH_THREADS:-1}" \
    "SH_FLAGS=${SH_FLAGS:-}" \
    "SH_SHARDS=$shards" \
    "SH_NAME=$name" \
    "SH_DIR=$(abs "$dir")"; do
    printf '%s=%q\n' "${var%%=*}" "${var#*=}"
  done
}

if [[ ${1:-} = describe ]]; then
  describe
  exit 0
fi
[[ $# -ge 2 ]] || { sed -n '2,/^set /p' "$0" | sed '$d' >&2; exit 2; }
job=$1 what=$2
[[ -f $job ]] || { echo "shard-job.sh: job file '$job': no such file" >&2; exit 2; }
# shellcheck disable=SC1090
source "$job"

# The raytrace-transport arguments of the whole job (into `args`); a shard adds --shard I/K.
transport_args() {
  args=("$SH_SCENE" --rows "$SH_ROWS" --basis "$SH_BASIS" --texel-samples "$SH_TEXEL_SAMPLES"
    --bounces "$SH_BOUNCES" --seed "$SH_SEED" --threads "$SH_THREADS" --quiet)
  if [[ $SH_ROWS = pixels ]]; then
    args+=(--width "$SH_WIDTH" --pixel-samples "$SH_PIXEL_SAMPLES")
    [[ -z $SH_HEIGHT ]] || args+=(--height "$SH_HEIGHT")
  fi
  # shellcheck disable=SC2206
  [[ -z $SH_FLAGS ]] || args+=($SH_FLAGS)
}

index() {
  [[ ${1:-} =~ ^[0-9]+$ ]] && (($1 < SH_SHARDS)) || {
    echo "shard-job.sh: shard '${1:-}': expected 0 ≤ I < $SH_SHARDS" >&2
    exit 2
  }
}

path() {
  case $1 in
    merged) echo "$SH_DIR/$SH_NAME.npy" ;;
    whole) echo "$SH_DIR/whole/$SH_NAME.npy" ;;
    *) index "$1" && echo "$SH_DIR/shards/$SH_NAME.shard-$1-of-$SH_SHARDS.npy" ;;
  esac
}

case $what in
  count) echo "$SH_SHARDS" ;;
  path) path "${3:-}" ;;
  done)
    out=$(path "${3:-}")
    [[ -f $out && -f $out.json && $out -nt $job && $out.json -nt $job ]]
    ;;
  shard)
    i=${3:-}
    out=$(path "$i")
    mkdir -p "$SH_DIR/shards" "$SH_DIR/run"
    transport_args
    # The tool's pid (`exec` keeps this shell's), for a test that kills one shard mid-run.
    echo $$ > "$SH_DIR/run/shard-$i.pid"
    exec "$SH_BIN/raytrace-transport" "${args[@]}" --shard "$i/$SH_SHARDS" -o "$out"
    ;;
  merge)
    shards=()
    for ((i = 0; i < SH_SHARDS; i++)); do shards+=("$(path "$i")"); done
    exec "$SH_BIN/shard-merge" --quiet "${shards[@]}" -o "$(path merged)"
    ;;
  whole)
    mkdir -p "$SH_DIR/whole"
    transport_args
    exec "$SH_BIN/raytrace-transport" "${args[@]}" -o "$(path whole)"
    ;;
  *) echo "shard-job.sh: '$what': expected shard, merge, whole, path, done or count" >&2; exit 2 ;;
esac
