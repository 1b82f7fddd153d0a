#!/usr/bin/env bash
# Clustered PCA benchmarks (issue 3) on the default scene's vertex transport, SH order 10 and
# cube:16 (made here by raytrace-transport, sidecars beside):
#   1. bench_cluster.py: `cluster` vs scikit-learn KMeans(k-means++, n_init=1), same K, seeds,
#      tol and threads; inertia ratio and time ratio        -> bench/results/cpca_cluster.csv
#   2. bench_svd.py: `pca-fit --mode svd` vs numpy/LAPACK SVD; error and time ratio
#                                                            -> bench/results/cpca_svd.csv
#   3. sweep.py: relit-image error vs storage for K x R, static vs iterative, k-means++ vs
#      random seeding, relight ms/frame, against the dense relight and mc-render
#                                  -> bench/results/cpca_sweep_<input>.csv and .svg
# Timings want a quiet machine: every CSV row records the 1-minute load average.
#
#   CPCA_BENCH_INPUTS (default "sh10")  transports the sweep covers; "sh10 cube16" adds cube:16,
#                                       (slow: one iterative K=64 R=8 cube:16 fit takes ~80 s on 2 cores)
#   CPCA_BENCH_THREADS (default "1 2")         thread counts of the side-by-side timings
#   CPCA_BENCH_REPEAT (default 3)
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${BIN:-target/release}
SCENE=assets/bunny/bunny_on_plane.gltf
ENV=assets/envmaps/courtyard.exr
TMP=bench/results/tmp/cpca
SWEEP_INPUTS=${CPCA_BENCH_INPUTS:-sh10}
THREADS=${CPCA_BENCH_THREADS:-"1 2"}
REPEAT=${CPCA_BENCH_REPEAT:-3}
mkdir -p "$TMP"
python3 -c "import numpy, sklearn, threadpoolctl, matplotlib" 2>/dev/null \
  || pip install --quiet numpy scikit-learn threadpoolctl matplotlib
cargo build --quiet --release --bin raytrace-transport --bin cluster --bin pca-fit --bin relight \
  --bin mc-render --bin img-compare
cargo build --quiet --release -p pca-fit --example reconstruct

for basis in sh:10 cube:16; do
  tag=${basis/:/}
  [ -f "$TMP/T_$tag.npy" ] || "$BIN/raytrace-transport" "$SCENE" --rows vertices --basis "$basis" \
    --quiet -o "$TMP/T_$tag.npy"
done
REF=$TMP/mc_ref_256_512spp.exr
[ -f "$REF" ] || "$BIN/mc-render" "$SCENE" --env "$ENV" --width 256 --height 256 --spp 512 --quiet -o "$REF"

echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
(cd bench/cpca && python3 bench_cluster.py "../../$TMP/T_sh10.npy" "../../$TMP/T_cube16.npy" \
  --cluster "../../$BIN/cluster" --threads $THREADS --repeat "$REPEAT" --csv ../results/cpca_cluster.csv)
(cd bench/cpca && python3 bench_svd.py "../../$TMP/T_sh10.npy" "../../$TMP/T_cube16.npy" \
  --pca-fit "../../$BIN/pca-fit" --threads $THREADS --repeat "$REPEAT" --csv ../results/cpca_svd.csv)
for tag in $SWEEP_INPUTS; do
  python3 bench/cpca/sweep.py "$TMP/T_$tag.npy" --ref "$REF" --env "$ENV" --bin "$BIN" \
    --reconstruct "$BIN/examples/reconstruct" --threads "$(nproc)" \
    --csv "bench/results/cpca_sweep_$tag.csv" --svg "bench/results/cpca_sweep_$tag.svg"
done
