#!/usr/bin/env bash
# The DTIT artefact sheet: for each kept-coefficient count K, the relit total and indirect
# images next to the Mitsuba 3 reference (indirect = full − direct), from the images that
# examples/dtit_sweep wrote to DIR (k<K>_{total,indirect}.exr). Low K shows the Haar blocks the
# lecture warns about. Writes bench/results/dtit_sheet.png (rows: K; columns: total | reference |
# indirect | reference; total at −1 EV). Needs python3 with Pillow (bench only).
#   bench/dtit/sheet.sh DIR K1,K2,...
set -euo pipefail
cd "$(dirname "$0")/../.."
DIR=$1; KEEPS=$2
IMGCMP=${IMGCMP:-target/release/img-compare}
FULL=assets/refs/cornell_point_full.exr; DIRECT=assets/refs/cornell_point_direct.exr
rows=()
for k in ${KEEPS//,/ }; do
  $IMGCMP "$DIR/k${k}_total.exr" $FULL --side-by-side "$DIR/sheet_k${k}_total.png" --exposure -1 >/dev/null
  $IMGCMP "$DIR/k${k}_indirect.exr" $FULL --minus $DIRECT --side-by-side "$DIR/sheet_k${k}_indirect.png" >/dev/null
  rows+=("$k")
done
python3 - "$DIR" bench/results/dtit_sheet.png "${rows[@]}" <<'PY'
import sys
from PIL import Image, ImageDraw
d, out, keeps = sys.argv[1], sys.argv[2], sys.argv[3:]
tiles = [[Image.open(f"{d}/sheet_k{k}_{c}.png") for c in ("total", "indirect")] for k in keeps]
w, h = tiles[0][0].size
label = 16
sheet = Image.new("RGB", (2 * w, len(keeps) * (h + label)), "white")
draw = ImageDraw.Draw(sheet)
for i, (k, (total, indirect)) in enumerate(zip(keeps, tiles)):
    y = i * (h + label)
    draw.text((4, y + 2), f"K = {k} per row: total | Mitsuba full      indirect | Mitsuba full - direct (total at -1 EV)", fill="black")
    sheet.paste(total, (0, y + label)); sheet.paste(indirect, (w, y + label))
sheet.save(out)
print(out)
PY
