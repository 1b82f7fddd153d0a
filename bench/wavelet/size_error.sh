#!/usr/bin/env bash
# size_error.sh T.npy [ENV...]: the size-versus-error curve of wavelet-encode on a dense cube:R
# transport T.npy (with its sidecar): kept coefficients per row from 1% to 25%, ranked by
# magnitude, by support-area-weighted magnitude and by expected lighting energy (--weight
# lighting over the ENV maps), with and without 8- and 12-bit quantisation. One CSV row per
# point under bench/results/wavelet_size_error.csv (statistics from each output's sidecar).
set -euo pipefail
in=$1; shift
envs=("$@"); [ ${#envs[@]} -gt 0 ] || envs=(assets/envmaps/courtyard.exr assets/envmaps/sunrise.exr)
bin=${WAVELET:-target/release/wavelet-encode}
csv=${CSV:-bench/results/wavelet_size_error.csv}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cols=$(python3 -c "import numpy as np,sys; print(np.load(sys.argv[1], mmap_mode='r').shape[1])" "$in")
lighting=(); for e in "${envs[@]}"; do lighting+=(--lighting "$e"); done
mkdir -p "$(dirname "$csv")"
[ -f "$csv" ] || echo "date,machine,input,cols,keep_percent,weight,bits,nnz_per_row,kept_energy,relative_error,dense_bytes,npz_bytes,compression_ratio,packed_ratio,rows_per_s" > "$csv"
for pct in 1 2 5 10 25; do
  n=$(( cols * pct / 100 ))
  for weight in magnitude area lighting; do
    extra=(); [ "$weight" = lighting ] && extra=("${lighting[@]}")
    for bits in none 12 8; do
      q=(); [ "$bits" = none ] || q=(--quantize "$bits")
      "$bin" "$in" --keep-top "$n" --weight "$weight" "${extra[@]}" "${q[@]}" --quiet -o "$tmp/T.npz"
      python3 - "$tmp/T.npz.json" "$in" "$cols" "$pct" "$weight" "$bits" >> "$csv" <<'PY'
import json, sys, time, platform
s = json.load(open(sys.argv[1]))["statistics"]
print(",".join(map(str, [time.strftime("%Y-%m-%d %H:%M"), platform.node(), *sys.argv[2:7],
    f"{s['nnz_per_row']:.1f}", f"{s['kept_energy_fraction']:.6f}", f"{s['relative_frobenius_error']:.4e}",
    int(s['dense_f32_bytes']), s['npz_bytes'], f"{s['compression_ratio']:.2f}", f"{s['packed_compression_ratio']:.2f}",
    f"{s['rows_per_second']:.0f}"])))
PY
    done
  done
done
column -s, -t < "$csv" | tail -n 45
