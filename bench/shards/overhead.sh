#!/usr/bin/env bash
# make bench-shards: what sharding costs. One raytrace-transport job, run three ways on the
# same cores:
#   whole  the unsharded run, --threads $CORES (timed before and after the others: the spread
#          of the two says how noisy the machine is; their mean is the baseline)
#   make   K shards of 1 thread, `make -j$CORES shards` (pipelines/shards.mk), then shard-merge
#   slurm  the same K shards as a job array on the local single-node Slurm of the tests
#          (tests/slurm/cluster.sh), from submit.sh until the merged file is in place (the
#          cluster's start is not counted)
# and the wall-time ratio of each to the baseline (issue 13: floor ≤ 1.10, goal ≤ 1.03). Every
# merged file is compared byte for byte with the unsharded one. Writes
# bench/results/shards_overhead.csv; the machine and its load average go in its first line.
# Knobs: K, CORES, SCENE, BASIS, WIDTH, PIXEL_SAMPLES, TEXEL_SAMPLES, PROFILE; SLURM=0 skips the
# Slurm run (it needs root and slurm-wlm, as the test does).
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$PWD
K=${K:-8}
CORES=${CORES:-2}
SCENE=${SCENE:-assets/bunny/bunny_on_plane.gltf}
BASIS=${BASIS:-cube:16}
WIDTH=${WIDTH:-128}
PIXEL_SAMPLES=${PIXEL_SAMPLES:-16}
TEXEL_SAMPLES=${TEXEL_SAMPLES:-4}
PROFILE=${PROFILE:-release}
SLURM=${SLURM:-1}
BIN=$repo/target/$PROFILE
TMP=$repo/bench/results/tmp/shards
CSV=bench/results/shards_overhead.csv
cargo build --quiet --profile "$PROFILE" --bin raytrace-transport --bin shard-merge
rm -rf "$TMP"
mkdir -p "$TMP" bench/results

load() { cut -d' ' -f1-3 /proc/loadavg; }
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.3f", b - a }'; }
# job DIR THREADS SHARDS: a job file for the benchmark's job in DIR.
job() {
  mkdir -p "$1"
  SH_BIN=$BIN SH_SCENE=$repo/$SCENE SH_ROWS=pixels SH_BASIS=$BASIS SH_WIDTH=$WIDTH \
    SH_PIXEL_SAMPLES=$PIXEL_SAMPLES SH_TEXEL_SAMPLES=$TEXEL_SAMPLES SH_THREADS=$2 SH_SHARDS=$3 SH_DIR=$1 \
    pipelines/shard-job.sh describe > "$1/job.env"
}
machine="$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
load_before=$(load)
echo "# $machine; load average before $load_before; $SCENE pixels $BASIS width $WIDTH pixel-samples $PIXEL_SAMPLES texel-samples $TEXEL_SAMPLES; K=$K on $CORES cores; profile $PROFILE" > "$CSV.tmp"
echo "method,shards,threads_per_shard,concurrent,seconds,ratio,identical" >> "$CSV.tmp"

job "$TMP/whole" "$CORES" 1
whole_run() {
  local t0
  t0=$(now)
  pipelines/shard-job.sh "$TMP/whole/job.env" whole
  since "$t0"
}
echo "whole (1 process, $CORES threads) ..." >&2
w1=$(whole_run)
whole=$(pipelines/shard-job.sh "$TMP/whole/job.env" path whole)

echo "make -j$CORES ($K shards) ..." >&2
job "$TMP/make" 1 "$K"
t0=$(now)
# -o: the tools are built (above); make must not run cargo (its names are relative, as here).
make --no-print-directory -j"$CORES" -o "target/$PROFILE/raytrace-transport" -o "target/$PROFILE/shard-merge" \
  PROFILE="$PROFILE" shards \
  SCENE="$SCENE" SHARDS="$K" SH_BASIS="$BASIS" SH_WIDTH="$WIDTH" SH_PIXEL_SAMPLES="$PIXEL_SAMPLES" \
  SH_TEXEL_SAMPLES="$TEXEL_SAMPLES" SH_THREADS=1 SH_DIR="$TMP/make" >&2
t_make=$(since "$t0")
cmp -s "$(pipelines/shard-job.sh "$TMP/make/job.env" path merged)" "$whole" && same_make=yes || same_make=no

t_slurm= same_slurm=
if ((SLURM)); then
  echo "slurm ($K-task array on the local cluster) ..." >&2
  job "$TMP/slurm" 1 "$K"
  status=0
  tests/slurm/cluster.sh with "$TMP/cluster" bench/shards/slurm_run.sh "$TMP/slurm/job.env" "$TMP/slurm/seconds" >&2 || status=$?
  if ((status == 77)); then
    echo "slurm: skipped (see above)" >&2
  elif ((status != 0)); then
    echo "slurm run failed (exit $status)" >&2
    exit 1
  else
    t_slurm=$(cat "$TMP/slurm/seconds")
    cmp -s "$(pipelines/shard-job.sh "$TMP/slurm/job.env" path merged)" "$whole" && same_slurm=yes || same_slurm=no
  fi
fi

echo "whole again ..." >&2
w2=$(whole_run)
base=$(awk -v a="$w1" -v b="$w2" 'BEGIN { printf "%.3f", (a + b) / 2 }')
row() { awk -v m="$1" -v k="$2" -v t="$3" -v c="$4" -v s="$5" -v b="$base" -v same="$6" \
  'BEGIN { printf "%s,%s,%s,%s,%.2f,%.3f,%s\n", m, k, t, c, s, s / b, same }'; }
{
  row whole-before 1 "$CORES" 1 "$w1" yes
  row whole-after 1 "$CORES" 1 "$w2" yes
  row make-j"$CORES" "$K" 1 "$CORES" "$t_make" "$same_make"
  [[ -z $t_slurm ]] || row slurm-array "$K" 1 "$CORES" "$t_slurm" "$same_slurm"
  echo "# load average after $(load); baseline = mean of the two whole runs, $(printf '%.2f' "$base") s"
} >> "$CSV.tmp"
mv "$CSV.tmp" "$CSV"
grep '^#' "$CSV"
grep -v '^#' "$CSV" | column -s, -t
[[ $same_make = yes && ${same_slurm:-yes} = yes ]] || { echo "a merged transport differs from the unsharded one" >&2; exit 1; }
