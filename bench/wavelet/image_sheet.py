#!/usr/bin/env python3
"""Image sheet of one map (k_sweep.sh's images): top row the mc-render reference, Haar K=100,
SH order 10 (100 coefficients), Haar K=1000; bottom row the uncompressed cube relight and the
absolute errors against it, ×4 (`idiff -abs -scale 4`), so SH's blur and Haar's blocks show.

usage: image_sheet.py --tmp DIR --env NAME [--rule transport] [--order10 10] -o SHEET.png
"""
import argparse
import os
import subprocess
import tempfile

from PIL import Image, ImageDraw


def to_png(exr, png):
    subprocess.run(["oiiotool", exr, "--colorconvert", "linear", "sRGB", "-d", "uint8", "-o", png], check=True)


def abs_error_png(test, ref, png, scratch):
    err = os.path.join(scratch, os.path.basename(png) + ".exr")
    # idiff exits non-zero when the images differ, which they do: only the file matters.
    subprocess.run(["idiff", "-abs", "-scale", "4", "-o", err, test, ref], stdout=subprocess.DEVNULL)
    to_png(err, png)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--tmp", required=True)
    p.add_argument("--env", required=True)
    p.add_argument("--rule", default="transport")
    p.add_argument("--order10", default="10")
    p.add_argument("-o", dest="out", required=True)
    a = p.parse_args()
    t, e = a.tmp, a.env
    dense = f"{t}/dense_{e}.exr"
    tiles = [
        (f"{t}/mc_{e}.exr", "mc-render reference"),
        (f"{t}/haar_{e}_K100_{a.rule}.exr", f"Haar K=100 ({a.rule})"),
        (f"{t}/sh_{e}_L{a.order10}.exr", f"SH order {a.order10} ({int(a.order10) ** 2} coeffs)"),
        (f"{t}/haar_{e}_K1000_{a.rule}.exr", f"Haar K=1000 ({a.rule})"),
    ]
    with tempfile.TemporaryDirectory() as scratch:
        top, bottom = [], []
        for i, (exr, label) in enumerate(tiles):
            png = os.path.join(scratch, f"top{i}.png")
            to_png(exr, png)
            top.append((Image.open(png).convert("RGB"), label))
        png = os.path.join(scratch, "dense.png")
        to_png(dense, png)
        bottom.append((Image.open(png).convert("RGB"), "uncompressed cube transport"))
        for i, (exr, label) in enumerate(tiles[1:]):
            png = os.path.join(scratch, f"err{i}.png")
            abs_error_png(exr, dense, png, scratch)
            bottom.append((Image.open(png).convert("RGB"), f"|{label.split(' (')[0]} - cube| x4"))
        w, h = top[0][0].size
        scale = max(1, 256 // w)
        label_h = 16
        sheet = Image.new("RGB", (4 * w * scale, 2 * (h * scale + label_h)), "white")
        draw = ImageDraw.Draw(sheet)
        for row, images in enumerate([top, bottom]):
            for col, (im, label) in enumerate(images):
                x, y = col * w * scale, row * (h * scale + label_h)
                draw.text((x + 3, y + 2), label, fill="black")
                sheet.paste(im.resize((w * scale, h * scale), Image.NEAREST), (x, y + label_h))
        sheet.save(a.out)
    print(f"image sheet: {a.out}")


if __name__ == "__main__":
    main()
