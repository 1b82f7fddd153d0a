#!/usr/bin/env python3
"""heldout_maps.py OUT_DIR [HEIGHT]: two lat-long maps that no leave-one-out fold of
bench/wavelet/loo.sh ever sees (and that no test tunes to), written as flat Radiance .hdr:

  dawn.hdr      a 1° sun 3° above the horizon at azimuth 150° (a new place and a lower sun
                than sunrise or sunset) over a pale dawn sky;
  lamp_room.hdr a dim room with five tiny lamps (1–2°) at azimuths and elevations none of
                the ten maps uses, and a small low window.

The same conventions as formats/examples/synthetic_envmaps.rs (azimuth = u·360°, elevation =
90° − v·180°, 4×4 supersampling per texel), but other places and sizes. Deterministic."""
import sys
import numpy as np


def disc(az, el, az0, el0, radius):
    """1 inside the disc of angular radius `radius` (degrees) around (az0, el0)."""
    a, e, a0, e0 = map(np.radians, (az, el, az0, el0))
    cos_d = np.sin(e) * np.sin(e0) + np.cos(e) * np.cos(e0) * np.cos(a - a0)
    return (cos_d >= np.cos(np.radians(radius))).astype(np.float64)


def rect(az, el, az0, el0, half_w, half_h):
    da = (az - az0 + 180.0) % 360.0 - 180.0
    return ((np.abs(da) <= half_w) & (np.abs(el - el0) <= half_h)).astype(np.float64)


def background(el, zenith, horizon, ground):
    y = np.sin(np.radians(el))[..., None]
    sky = horizon + (zenith - horizon) * np.sqrt(np.clip(y, 0, 1))
    gnd = horizon + (ground - horizon) * (np.sqrt(np.clip(-y, 0, 1)) * 0.5 + 0.5)
    return np.where(y >= 0, sky, gnd)


def dawn(az, el):
    img = background(el, np.array([0.2, 0.3, 0.6]), np.array([1.0, 0.75, 0.6]), np.array([0.1, 0.08, 0.07]))
    return img + disc(az, el, 150.0, 3.0, 1.0)[..., None] * np.array([3000.0, 2200.0, 1400.0])


def lamp_room(az, el):
    img = background(el, np.full(3, 0.05), np.full(3, 0.04), np.full(3, 0.02))
    for a0, e0, r, l in [(75, 12, 1.5, 500), (135, 30, 1.0, 900), (205, 48, 2.0, 400), (320, 22, 1.2, 700),
                         (350, 65, 1.8, 450)]:
        img = img + disc(az, el, a0, e0, r)[..., None] * np.array([l, 0.85 * l, 0.6 * l])
    return img + rect(az, el, 260.0, 10.0, 6.0, 8.0)[..., None] * np.array([2.0, 2.2, 2.6])


def write_hdr(path, img):
    """Flat (not run-length encoded) RGBE scanlines."""
    h, w, _ = img.shape
    m = img.max(axis=2)
    e = np.where(m > 1e-32, np.floor(np.log2(np.maximum(m, 1e-32))) + 1, 0)
    scale = np.where(m > 1e-32, 256.0 / np.exp2(e), 0.0)
    rgbe = np.zeros((h, w, 4), np.uint8)
    rgbe[..., :3] = np.clip(np.floor(img * scale[..., None]), 0, 255)
    rgbe[..., 3] = np.where(m > 1e-32, e + 128, 0)
    with open(path, "wb") as f:
        f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + f"-Y {h} +X {w}\n".encode())
        f.write(rgbe.tobytes())


def main():
    out = sys.argv[1]
    h = int(sys.argv[2]) if len(sys.argv) > 2 else 256
    w, ss = 2 * h, 4
    for name, fn in [("dawn", dawn), ("lamp_room", lamp_room)]:
        acc = np.zeros((h, w, 3))
        for sy in range(ss):
            for sx in range(ss):
                u = (np.arange(w) + (sx + 0.5) / ss) / w
                v = (np.arange(h) + (sy + 0.5) / ss) / h
                az, el = np.meshgrid(u * 360.0, 90.0 - v * 180.0)
                acc += fn(az, el)
        write_hdr(f"{out}/{name}.hdr", acc / ss**2)


if __name__ == "__main__":
    main()
