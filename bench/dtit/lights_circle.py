#!/usr/bin/env python3
"""A LIGHTS.json sequence for the Cornell box (metres): per frame, a point light moving on a
circle under the ceiling and a spot sweeping the floor (conventions of DESIGN.md)."""
import argparse, json, math

p = argparse.ArgumentParser(description=__doc__)
p.add_argument("--frames", type=int, default=8)
p.add_argument("--intensity", type=float, default=0.5)
a = p.parse_args()
frames = []
for f in range(a.frames):
    t = 2 * math.pi * f / a.frames
    point = {"type": "point", "name": "circle", "color": [1, 1, 1], "intensity": a.intensity,
             "position": [0.278 + 0.15 * math.cos(t), 0.45, 0.279 + 0.15 * math.sin(t)]}
    aim = [0.278 + 0.2 * math.cos(-t), 0.0, 0.279 + 0.2 * math.sin(-t)]
    src = [0.278, 0.5, 0.1]
    spot = {"type": "spot", "name": "sweep", "color": [1, 0.9, 0.7], "intensity": 0.3,
            "position": src, "direction": [aim[i] - src[i] for i in range(3)],
            "spot": {"innerConeAngle": 0.25, "outerConeAngle": 0.45}}
    frames.append([point, spot])
print(json.dumps(frames, indent=1))
