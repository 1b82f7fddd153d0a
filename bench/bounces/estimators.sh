#!/usr/bin/env bash
# Bounce estimators side by side (issue 14, "low-noise bounce light"): `--bounce-estimator
# paths` (128 independent paths per receiver) against `cache` (the transfer cache, its defaults)
# on one-bounce cube:32 pixel rows with 4 pixel samples, streamed into relight (256² dense rows
# are 4.8 GB) and compared with img-compare:
#
#   - the default view at BENCH_RES (default 256) against Mitsuba's
#     assets/refs/bunny_courtyard_onebounce.exr inside assets/refs/bunny_mask.exr;
#   - a held-out view no test tunes to (a glTF copy of the scene with another camera) under the
#     courtyard and sunrise maps at BENCH_HELD_RES (default 128) against mc-render
#     --max-depth 3 at BENCH_REF_SPP (default 4096) spp, inside the surfaces of that view
#     (a mask made from an mc-render of the view's background: whole-surface pixels);
#   - vertex rows (sh:10) relit through the default camera against the Mitsuba reference.
#
# Precompute cost is CPU time (user + sys of raytrace-transport alone): the machine may be
# shared. Rows: bench/results/bounce_estimators.csv.
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${BIN:-target/release}
RES=${BENCH_RES:-256}
HELD_RES=${BENCH_HELD_RES:-128}
REF_SPP=${BENCH_REF_SPP:-4096}
SCENE=assets/bunny/bunny_on_plane.gltf
TMP=bench/results/tmp/bounce_estimators
CSV=bench/results/bounce_estimators.csv
mkdir -p "$TMP"
cpu() { awk '{print $1 + $2}' "$1"; }
field() { tr ' ' '\n' < "$1" | awk -v k="$2" 'prev == k {print; exit} {prev = $0}'; }
echo "case,estimator,precompute_cpu_s,rel_rmse,mean_ratio,records,record_paths" > "$CSV"
row() { # case estimator time-file compare-file sidecar
  local stats
  stats=$(python3 -c "import json,sys; c=json.load(open(sys.argv[1]))['statistics'].get('bounce_cache'); print(f\"{c['records']},{c['record_paths']}\" if c else ',')" "$5")
  echo "$1,$2,$(cpu "$3"),$(field "$4" rel_rmse),$(field "$4" mean_ratio),$stats" | tee -a "$CSV"
}

# ---- the default view against Mitsuba ----------------------------------------------------------
for est in paths cache; do
  d=$TMP/mitsuba_$est
  mkdir -p "$d"
  /usr/bin/time -f '%U %S' -o "$d/time" "$BIN/raytrace-transport" "$SCENE" --rows pixels --basis cube:32 \
    --width "$RES" --pixel-samples 4 --bounces 1 --bounce-estimator "$est" --quiet -o - --sidecar "$d/T.json" |
    "$BIN/relight" - --sidecar "$d/T.json" --env assets/envmaps/courtyard.exr -o "$d/relit.exr" --quiet
  "$BIN/img-compare" "$d/relit.exr" assets/refs/bunny_courtyard_onebounce.exr \
    --mask assets/refs/bunny_mask.exr > "$d/cmp.txt"
  row "pixels_${RES}_mitsuba_courtyard" "$est" "$d/time" "$d/cmp.txt" "$d/T.json"
done

# ---- a held-out view against mc-render ---------------------------------------------------------
held=$TMP/held
mkdir -p "$held"
ln -sf "$PWD/assets/bunny/bunny_on_plane.bin" "$held/"
python3 - "$SCENE" "$held/side.gltf" <<'EOF'
import json, math, sys
g = json.load(open(sys.argv[1]))
eye, target = [2.2, 1.5, 2.1], [0.0, 0.35, 0.0]
f = [t - e for t, e in zip(target, eye)]
n = math.sqrt(sum(x * x for x in f)); f = [x / n for x in f]
r = [-f[2], 0.0, f[0]]; n = math.sqrt(sum(x * x for x in r)); r = [x / n for x in r]   # f × +Y
u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
m = [[r[i], u[i], -f[i]] for i in range(3)]                                             # columns r, u, −f
w = math.sqrt(1 + m[0][0] + m[1][1] + m[2][2]) / 2
q = [(m[2][1] - m[1][2]) / (4 * w), (m[0][2] - m[2][0]) / (4 * w), (m[1][0] - m[0][1]) / (4 * w), w]
cam = next(n for n in g["nodes"] if "camera" in n)
cam["translation"], cam["rotation"] = eye, q
json.dump(g, open(sys.argv[2], "w"), indent=1)
EOF
# The view's surfaces: an mc-render of the environment alone (depth 1) under a constant map is
# black exactly where a surface is seen.
python3 - "$held/grey.hdr" <<'EOF'
import sys
w, h = 64, 32
with open(sys.argv[1], "wb") as f:
    f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n" % (h, w))
    f.write(bytes([128, 128, 128, 128]) * (w * h))   # 0.5 in every channel
EOF
"$BIN/mc-render" "$held/side.gltf" --env "$held/grey.hdr" --width "$HELD_RES" --spp 4 --max-depth 1 \
  --quiet -o "$held/background.exr" --png "$held/background.png"
# Mask (img-compare reads an HDR mask too): 1 where the background render is black (a
# surface covers the whole pixel), read from its PNG (8-bit, the PNG spec's row filters).
python3 - "$held/background.png" "$held/surfaces.hdr" <<'EOF'
import struct, sys, zlib
data = open(sys.argv[1], "rb").read()
p, idat = 8, b""
while p < len(data):
    n, kind = struct.unpack(">I", data[p:p + 4])[0], data[p + 4:p + 8]
    body = data[p + 8:p + 8 + n]
    p += 12 + n
    if kind == b"IHDR":
        w, h, depth, colour = struct.unpack(">IIBB", body[:10])
    elif kind == b"IDAT":
        idat += body
ch = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
raw, stride, prev, rows, q = zlib.decompress(idat), w * ch, [0] * (w * ch), [], 0
for y in range(h):
    f, line, out = raw[q], raw[q + 1:q + 1 + stride], [0] * stride
    q += 1 + stride
    for x in range(stride):
        a = out[x - ch] if x >= ch else 0
        b, c = prev[x], (prev[x - ch] if x >= ch else 0)
        if f == 0:
            pr = 0
        elif f == 1:
            pr = a
        elif f == 2:
            pr = b
        elif f == 3:
            pr = (a + b) // 2
        else:
            pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
            pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
        out[x] = (line[x] + pr) & 255
    rows.append(out)
    prev = out
with open(sys.argv[2], "wb") as f:
    f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n" % (h, w))
    for out in rows:
        for x in range(w):
            f.write(bytes([128, 128, 128, 129]) if out[x * ch] < 10 else bytes(4))  # 1.0 or 0
EOF
for env in courtyard sunrise; do
  [ -f "$held/mc_$env.exr" ] || "$BIN/mc-render" "$held/side.gltf" --env "assets/envmaps/$env.exr" \
    --width "$HELD_RES" --spp "$REF_SPP" --max-depth 3 --quiet -o "$held/mc_$env.exr"
done
for est in paths cache; do
  /usr/bin/time -f '%U %S' -o "$held/time_$est" "$BIN/raytrace-transport" "$held/side.gltf" --rows pixels \
    --basis cube:32 --width "$HELD_RES" --pixel-samples 4 --bounces 1 --bounce-estimator "$est" --quiet \
    -o "$held/T_$est.npy"
  for env in courtyard sunrise; do
    "$BIN/relight" "$held/T_$est.npy" --env "assets/envmaps/$env.exr" -o "$held/relit_${est}_$env.exr" --quiet
    "$BIN/img-compare" "$held/relit_${est}_$env.exr" "$held/mc_$env.exr" --mask "$held/surfaces.hdr" \
      > "$held/cmp_${est}_$env.txt"
    row "pixels_${HELD_RES}_heldout_view_${env}_vs_mc" "$est" "$held/time_$est" "$held/cmp_${est}_$env.txt" \
      "$held/T_$est.npy.json"
  done
  rm -f "$held/T_$est.npy"
done

# ---- vertex rows --------------------------------------------------------------------------------
for est in paths cache; do
  d=$TMP/vertices_$est
  mkdir -p "$d"
  /usr/bin/time -f '%U %S' -o "$d/time" "$BIN/raytrace-transport" "$SCENE" --rows vertices --basis sh:10 \
    --bounces 1 --bounce-estimator "$est" --quiet -o "$d/V.npy"
  "$BIN/relight" "$d/V.npy" --env assets/envmaps/courtyard.exr --width 128 -o "$d/relit.exr" --quiet
  "$BIN/img-compare" "$d/relit.exr" assets/refs/bunny_courtyard_onebounce.exr \
    --mask assets/refs/bunny_mask.exr > "$d/cmp.txt"
  row "vertices_sh10_mitsuba_courtyard" "$est" "$d/time" "$d/cmp.txt" "$d/V.npy.json"
done
