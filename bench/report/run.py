#!/usr/bin/env python3
"""make bench-report: one run that measures every relume method against the Mitsuba references.

For each method of the METHODS table (dense cube:R, SH order L, Haar with K lighting terms, CPCA
K clusters x R basis vectors, N diffuse bounces, DTIT with K kept terms) it records the
precompute time of each stage (wall and CPU = user + sys of the child processes), the stored bytes
(model file sizes), relight's median ms/frame, the relative RMSE inside the reference's mask
(img-compare; the 256^2 references are box-reduced to the report's resolution exactly), and the
time mc-render needs to reach the same error on the same reference (a ladder of sample counts,
interpolated log-log). It writes bench/results/report.csv, SVG plots under bench/report/ and
bench/REPORT.md. Every stage is a file under bench/results/tmp/report/<res>/ with a .stage.json
beside it (its command, wall and CPU seconds); a stage is skipped when its output and record exist,
the record's command is the same and neither its tool binary nor its inputs are newer (FORCE=1
reruns all), so a crash near the end costs only the stages after it, and new binaries (new
estimators) rerun exactly what they touch.

Knobs (environment): BIG=1 (256^2 instead of 128^2), RES, THREADS, FORCE=1, ONLY (a regular
expression: only the methods whose name matches), LADDER (mc-render spp, space-separated),
FRAMES (relight frames timed), BIN (default target/release), REPORT_NOTE (a line printed under
the machine, e.g. that it was loaded), NO_REPORT=1 (CSV only), SAVE_BEFORE=1 (also copy this
run's CSV to bench/results/report_before.csv: the "before" figures later runs are plotted
against). Method groups with disjoint stages may run as parallel invocations (ONLY=..., NO_REPORT=1);
a last plain invocation then finds every stage done and writes the report from their records.

To add a variant (a new estimator, a new flag), add one line to STAGES (how its model is built)
and one to METHODS (how it is relit and judged). A flag that only some versions of a tool have is
written opt("--flag", value...): it is passed only when the tool's --help lists it; a method whose
whole point is such a flag names it in `needs` and is left out (and listed as such) without it.
Python's standard library only: nothing else in relume needs Python.
"""

import csv
import datetime
import json
import math
import os
import platform
import re
import resource
import shlex
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
os.chdir(ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plots  # noqa: E402  (bench/report/plots.py: the hand-written SVG)

BIG = os.environ.get("BIG", "") == "1"
RES = int(os.environ.get("RES", "256" if BIG else "128"))
THREADS = os.environ.get("THREADS", str(os.cpu_count() or 1))
FORCE = os.environ.get("FORCE", "") == "1"
ONLY = re.compile(os.environ.get("ONLY", ".*"))
LADDER = [int(s) for s in os.environ.get("LADDER", "1 4 16 64 256 1024").split()]
FRAMES = os.environ.get("FRAMES", "16")
BIN = os.environ.get("BIN", "target/release")
NOTE = os.environ.get("REPORT_NOTE", "")
WORK = f"bench/results/tmp/report/{RES}"
CSV_PATH = "bench/results/report.csv"
BEFORE_CSV = "bench/results/report_before.csv"
FIG_DIR = "bench/report"
REPORT_MD = "bench/REPORT.md"
COMMIT = ""

BUNNY = "assets/bunny/bunny_on_plane.gltf"
CORNELL = "assets/cornell/cornell_box.gltf"
COURTYARD = "assets/envmaps/courtyard.exr"
PX = ["--width", str(RES), "--height", str(RES)]


class opt:
    """Arguments passed only when the stage's tool lists the flag (args[0]) in its --help."""

    def __init__(self, *args):
        self.args = list(args)


# ---- references: what each method's image is compared with --------------------------------
# key: (reference image, mask, mc-render arguments of the ladder that reaches the same error,
#       a label). A reference that is not a Mitsuba file is itself a stage (a long mc-render).
REFS = {
    "bunny_direct": ("assets/refs/bunny_courtyard_direct.exr", "assets/refs/bunny_mask.exr",
                     [BUNNY, "--env", COURTYARD, "--max-depth", "2"], "Mitsuba bunny_courtyard_direct"),
    "bunny_onebounce": ("assets/refs/bunny_courtyard_onebounce.exr", "assets/refs/bunny_mask.exr",
                        [BUNNY, "--env", COURTYARD, "--max-depth", "3"], "Mitsuba bunny_courtyard_onebounce"),
    # Two bounces (max_depth 4): assets/refs has no Mitsuba render of it; a long mc-render
    # (REF2_SPP paths per pixel, its own seed) stands in, and its noise is in the error.
    "bunny_twobounce": ("{mc_ref_depth4}", "assets/refs/bunny_mask.exr",
                        [BUNNY, "--env", COURTYARD, "--max-depth", "4"], "mc-render depth 4 (no Mitsuba ref)"),
    "cornell_full": ("assets/refs/cornell_point_full.exr", "assets/refs/cornell_mask.exr",
                     [CORNELL, "--max-depth", "-1"], "Mitsuba cornell_point_full"),
}
REF2_SPP = os.environ.get("REF2_SPP", "4096" if BIG else "2048")


MAPS_DIR = os.environ.get("MAPS_DIR", "bench/results/tmp/maps")
HELD_OUT_PRIOR_MAPS = ["assets/envmaps/sunrise.exr"] + [
    f"{MAPS_DIR}/{m}.exr" for m in ("interior_lamps", "interior_window", "night_lamps", "sun_sky", "sunset",
                                    "studio", "overcast", "ring_lights")]


def trace(rows, basis, *extra):
    return ("raytrace-transport", [BUNNY, "--rows", rows, "--basis", basis] + (PX if rows == "pixels" else [])
            + list(extra), ".npy")


# ---- stages: name -> (tool, arguments, output suffix). "{name}" is another stage's output. ----
STAGES = {
    # dense pixel rows, 4 jittered camera rays per pixel (first-light.mk's settings)
    "T_px_cube8": trace("pixels", "cube:8", "--pixel-samples", "4"),
    "T_px_cube16": trace("pixels", "cube:16", "--pixel-samples", "4"),
    "T_px_cube32": trace("pixels", "cube:32", "--pixel-samples", "4"),
    "T_px_sh4": trace("pixels", "sh:4", "--pixel-samples", "4"),
    "T_px_sh8": trace("pixels", "sh:8", "--pixel-samples", "4"),
    "T_px_sh10": trace("pixels", "sh:10", "--pixel-samples", "4"),
    "T_px_sh14": trace("pixels", "sh:14", "--pixel-samples", "4"),
    # Haar rows from the cube:32 pixel rows (wavelet.mk's keep rule)
    "W_cube32": ("wavelet-encode", ["{T_px_cube32}", "--keep-energy", "0.9999", "--quantize", "12"], ".npz"),
    # CPCA on sh:10 vertex rows (cpca.mk)
    "T_vx_sh10": trace("vertices", "sh:10", "--texel-samples", "4"),
    "L_sh10_k16": ("cluster", ["{T_vx_sh10}", "--k", "16", "--init", "kmeans++", "--seed", "0"], ".npy"),
    "L_sh10_k64": ("cluster", ["{T_vx_sh10}", "--k", "64", "--init", "kmeans++", "--seed", "0"], ".npy"),
    "P_sh10_k16_r4": ("pca-fit", ["{T_vx_sh10}", "--mode", "cpca", "--labels", "{L_sh10_k16}", "--rank", "4",
                                  "--iterate", "10"], ".npz"),
    "P_sh10_k64_r8": ("pca-fit", ["{T_vx_sh10}", "--mode", "cpca", "--labels", "{L_sh10_k64}", "--rank", "8",
                                  "--iterate", "10"], ".npz"),
    "P_sh10_k16_r16": ("pca-fit", ["{T_vx_sh10}", "--mode", "cpca", "--labels", "{L_sh10_k16}", "--rank", "16",
                                   "--iterate", "10"], ".npz"),
    # interreflections: cube:32 pixel rows (the one-bounce case) with N bounces (the default 128 bounce paths)
    "T_px_cube32_b1": trace("pixels", "cube:32", "--pixel-samples", "4", "--bounces", "1"),
    "T_px_cube32_b2": trace("pixels", "cube:32", "--pixel-samples", "4", "--bounces", "2"),
    # DTIT on the Cornell box (dtit.mk's settings), K coefficients kept per row
    "D_k64": ("dtit-build", [CORNELL, "--gathers", "1024"] + PX + ["--pixel-samples", "4", "--bounces", "8",
                                                                   "--keep-top", "64"], ".npz"),
    "D_k256": ("dtit-build", [CORNELL, "--gathers", "1024"] + PX + ["--pixel-samples", "4", "--bounces", "8",
                                                                    "--keep-top", "256"], ".npz"),
    "D_k1024": ("dtit-build", [CORNELL, "--gathers", "1024"] + PX + ["--pixel-samples", "4", "--bounces", "8",
                                                                     "--keep-top", "1024"], ".npz"),
    # Haar rows ranked by their rendered effect (issue 14): the lighting second moments of the
    # nine maps other than courtyard (make maps; courtyard, the judged map, is held out), pooled
    # per wavelet level, 256 of cube:32's 6144 kept (4 %), 8-bit levels with per-face-and-level
    # steps, packed (u16 columns, i8 levels)
    "W_cube32_lit": ("wavelet-encode", ["{T_px_cube32}", "--keep-top", "256", "--weight", "lighting"]
                     + [a for m in HELD_OUT_PRIOR_MAPS for a in ("--lighting", m)]
                     + ["--lighting-pool", "level", "--quantize", "8", "--quantize-scale", "face-level",
                        "--packed"], ".npz"),
    # DTIT with 4096 gathers and 1024 kept per row (relit with 16 edge samples below)
    "D_g4096_k1024": ("dtit-build", [CORNELL, "--gathers", "4096"] + PX + ["--pixel-samples", "4", "--bounces", "8",
                                                                          "--keep-top", "1024"], ".npz"),
    # the same with connected gather strata, footprints over what each gather sees and a random
    # transfer sample per pixel (dtit-build --gather-strata, --footprint-region, --transfer-pick)
    "D_g4096_k1024_strata": ("dtit-build", [CORNELL, "--gathers", "4096"] + PX
                             + ["--pixel-samples", "4", "--bounces", "8", "--keep-top", "1024",
                                "--gather-strata", "connected", "--gather-footprint", "16",
                                "--footprint-region", "seen", "--transfer-pick", "random"], ".npz"),
    # the stand-in reference of two bounces
    "mc_ref_depth4": ("mc-render", [BUNNY, "--env", COURTYARD, "--max-depth", "4", "--spp", REF2_SPP,
                                    "--seed", "7"] + PX, ".exr"),
}

# ---- methods: (name, family, parameter, reference, model stage, relight arguments, needs) ----
# The model stage's chain of inputs is its precompute; `needs` = (tool, flag) the method exists for.
ENV = ["--env", COURTYARD] + PX
HAAR = ENV + ["--select", "transport", "--terms"]
METHODS = [
    ("cube:8", "cube R", 8, "bunny_direct", "T_px_cube8", ENV, None),
    ("cube:16", "cube R", 16, "bunny_direct", "T_px_cube16", ENV, None),
    ("cube:32", "cube R", 32, "bunny_direct", "T_px_cube32", ENV, None),
    ("sh:4", "SH L", 4, "bunny_direct", "T_px_sh4", ENV, None),
    ("sh:8", "SH L", 8, "bunny_direct", "T_px_sh8", ENV, None),
    ("sh:10", "SH L", 10, "bunny_direct", "T_px_sh10", ENV, None),
    ("sh:14", "SH L", 14, "bunny_direct", "T_px_sh14", ENV, None),
    ("sh:10 hann", "SH L window", 10, "bunny_direct", "T_px_sh10", ENV + ["--sh-window", "hann"],
     ("relight", "--sh-window")),
    ("sh:14 hann", "SH L window", 14, "bunny_direct", "T_px_sh14", ENV + ["--sh-window", "hann"],
     ("relight", "--sh-window")),
    ("sh:14 lanczos", "SH L window", 14, "bunny_direct", "T_px_sh14", ENV + ["--sh-window", "lanczos"],
     ("relight", "--sh-window")),
    ("haar K=50", "Haar K", 50, "bunny_direct", "W_cube32", HAAR + ["50"], None),
    ("haar K=200", "Haar K", 200, "bunny_direct", "W_cube32", HAAR + ["200"], None),
    ("haar K=1000", "Haar K", 1000, "bunny_direct", "W_cube32", HAAR + ["1000"], None),
    ("haar lit-256 K=200", "Haar K, rendered-error rows", 200, "bunny_direct", "W_cube32_lit", HAAR + ["200"],
     ("wavelet-encode", "--packed")),
    ("haar lit-256 all", "Haar K, rendered-error rows", "all", "bunny_direct", "W_cube32_lit", ENV,
     ("wavelet-encode", "--packed")),
    ("cpca 16x4", "CPCA KxR", "16x4", "bunny_direct", "P_sh10_k16_r4", ENV, None),
    ("cpca 16x16", "CPCA KxR", "16x16", "bunny_direct", "P_sh10_k16_r16", ENV, None),
    ("cpca 64x8", "CPCA KxR", "64x8", "bunny_direct", "P_sh10_k64_r8", ENV, None),
    ("bounces 0", "bounces N", 0, "bunny_direct", "T_px_cube32", ENV, None),
    ("bounces 1", "bounces N", 1, "bunny_onebounce", "T_px_cube32_b1", ENV, None),
    ("bounces 2", "bounces N", 2, "bunny_twobounce", "T_px_cube32_b2", ENV, None),
    ("dtit K=64", "DTIT K", 64, "cornell_full", "D_k64", [], None),
    ("dtit K=256", "DTIT K", 256, "cornell_full", "D_k256", [], None),
    ("dtit K=1024", "DTIT K", 1024, "cornell_full", "D_k1024", [], None),
    ("dtit g4096 K=1024 edges 16", "DTIT K, 4096 gathers, edge samples", 1024, "cornell_full", "D_g4096_k1024",
     ["--edge-samples", "16"], ("relight", "--edge-samples")),
    ("dtit g4096 K=1024 edges 16 strata", "DTIT K, 4096 gathers, edge samples, connected strata", 1024,
     "cornell_full", "D_g4096_k1024_strata", ["--edge-samples", "16"], ("dtit-build", "--gather-strata")),
]

HELP = {}


def tool_help(tool):
    if tool not in HELP:
        HELP[tool] = subprocess.run([f"{BIN}/{tool}", "--help"], capture_output=True, text=True).stdout
    return HELP[tool]


def has_flag(tool, flag):
    return re.search(r"(^|\s)" + re.escape(flag) + r"[\s=,]", tool_help(tool)) is not None


def stage_path(name):
    return f"{WORK}/{name}{STAGES[name][2]}"


def deps_of(args):
    return [m for a in args if isinstance(a, str) for m in re.findall(r"\{(\w+)\}", a)]


def expand(tool, args):
    out = []
    for a in args:
        if isinstance(a, opt):
            if has_flag(tool, a.args[0]):
                out += a.args
        else:
            out.append(re.sub(r"\{(\w+)\}", lambda m: stage_path(m.group(1)), a))
    return out


def timed(cmd):
    """Runs cmd; returns (wall s, CPU s of the child: user + sys)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.monotonic()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.monotonic() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        sys.exit(f"bench-report: failed ({proc.returncode}): {shlex.join(cmd)}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


COMMANDS = []  # every command this run's figures come from, in order
RAN = []  # the records of the stages this invocation executed (not skipped)
RECORDS = {}  # command -> record, of every stage this run's figures come from


def run_stage(out, cmd, label, inputs=()):
    """Runs a command writing `out`; returns its record {cmd, wall_s, cpu_s}. Skipped (the stored
    record returned) when `out` and its record exist, the record's command is this one and
    neither the tool binary nor any input is newer than `out`; FORCE=1 reruns every stage."""
    record_path = out + ".stage.json"
    joined = shlex.join(cmd)
    COMMANDS.append(joined)
    if not FORCE and os.path.exists(out) and os.path.exists(record_path):
        with open(record_path) as f:
            rec = json.load(f)
        newest = max([os.path.getmtime(p) for p in [cmd[0], *inputs] if os.path.exists(p)], default=0)
        if rec.get("cmd") == joined and newest <= os.path.getmtime(out):
            RECORDS[joined] = rec
            return rec
    if os.path.exists(record_path):
        os.remove(record_path)
    wall, cpu = timed(cmd)
    rec = {"cmd": joined, "wall_s": wall, "cpu_s": cpu}
    RAN.append(rec)
    RECORDS[joined] = rec
    with open(record_path + ".tmp", "w") as f:
        json.dump(rec, f, indent=1)
    os.replace(record_path + ".tmp", record_path)
    print(f"  {label:<34} {wall:8.1f} s wall {cpu:8.1f} s CPU", file=sys.stderr, flush=True)
    return rec


def build(name, done):
    """Builds stage `name` after its inputs; returns the names of its chain, inputs first."""
    if name in done:
        return done[name]
    tool, args, _ = STAGES[name]
    chain = []
    for d in deps_of(args):
        for s in build(d, done):
            if s not in chain:
                chain.append(s)
    cmd = [f"{BIN}/{tool}"] + expand(tool, args) + ["--threads", THREADS, "--quiet", "-o", stage_path(name)]
    assets = [a for a in args if isinstance(a, str) and a.startswith("assets/")]
    inputs = [stage_path(d) for d in deps_of(args)] + assets
    run_stage(stage_path(name), cmd, name, inputs)
    chain.append(name)
    done[name] = chain
    return chain


def record(out):
    with open(out + ".stage.json") as f:
        return json.load(f)


def compare(test, ref, mask, *extra):
    """img-compare's figures (rel_rmse, mean_ratio, ...) inside the mask."""
    js = test + "." + re.sub(r"\W", "_", os.path.basename(ref) + "_".join(extra)) + ".cmp.json"
    subprocess.run([f"{BIN}/img-compare", test, ref, "--mask", mask, *extra, "--json", js],
                   check=True, stdout=subprocess.DEVNULL)
    with open(js) as f:
        return json.load(f)


def ref_image(key, done):
    path = REFS[key][0]
    m = re.fullmatch(r"\{(\w+)\}", path)
    if m:
        build(m.group(1), done)
        return stage_path(m.group(1))
    return path


def ladder(key, done):
    """mc-render at each spp of LADDER on the reference's scene: [(spp, wall s, cpu s, error)]."""
    _, mask, args, _ = REFS[key]
    ref = ref_image(key, done)
    points = []
    for spp in LADDER:
        out = f"{WORK}/mc_{key}_{spp}.exr"
        cmd = [f"{BIN}/mc-render"] + args + PX + ["--spp", str(spp), "--seed", "1", "--threads", THREADS,
                                                  "--quiet", "-o", out]
        rec = run_stage(out, cmd, f"mc-render {key} {spp} spp", [a for a in args if a.startswith("assets/")])
        points.append((spp, rec["wall_s"], rec["cpu_s"], compare(out, ref, mask)["rel_rmse"]))
    return points


def time_model(points, col):
    """Least-squares time = a + b * spp over the ladder (column col: 1 wall, 2 CPU): one short run
    on a shared machine is noisy, the fitted line is not; a and b are kept non-negative."""
    xs = [p[0] for p in points]
    ys = [p[col] for p in points]
    n, mx, my = len(xs), sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if n > 1 and sxx > 0 else my / max(mx, 1)
    b = max(b, 0.0)
    a = max(my - b * mx, 0.0)
    return lambda spp: a + b * spp


def spp_to_error(points, err):
    """The spp at which mc-render's error is err, log-log in (spp, error): between the two ladder
    points that bracket it, or beyond the last point along the least-squares slope of the last
    three; (spp, how). The error along the ladder is noisy at small counts: its running minimum is
    used (more samples never hurt)."""
    env, best = [], math.inf
    for spp, _, _, e in sorted(points):
        if 0 < e < best:
            env.append((spp, e))
            best = e
    if err >= env[0][1]:
        return env[0][0], "below first point"
    for (s0, e0), (s1, e1) in zip(env, env[1:]):
        if e1 <= err <= e0:
            f = (math.log(err) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(s0) + f * (math.log(s1) - math.log(s0))), "interpolated"
    tail = env[-3:]
    if len(tail) >= 2:
        xs = [math.log(s) for s, _ in tail]
        ys = [math.log(e) for _, e in tail]
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    else:
        slope = -0.5  # Monte Carlo's 1/sqrt(N)
    slope = min(slope, -0.05)  # a flat tail (the reference's own noise) would give no answer
    s_last, e_last = env[-1]
    return math.exp(math.log(s_last) + (math.log(err) - math.log(e_last)) / slope), "extrapolated"


def relight(method, done):
    name, family, param, key, model, args, needs = method
    tag = re.sub(r"\W+", "_", name)
    out = f"{WORK}/relit_{tag}.exr"
    timings = f"{WORK}/relit_{tag}.timings.json"
    cmd = [f"{BIN}/relight", stage_path(model)] + expand("relight", args) + [
        "--frames", FRAMES, "--threads", THREADS, "--quiet", "-o", out, "--timings", timings]
    run_stage(out, cmd, f"relight {name}", [stage_path(model)] + [a for a in args if isinstance(a, str)
                                                                   and a.startswith("assets/")])
    with open(timings) as f:
        ms = json.load(f)["median_ms"]["total"]
    return out, ms


def measure(method, done, ladders):
    name, family, param, key, model, args, needs = method
    chain = build(model, done)
    out, ms = relight(method, done)
    ref, mask = ref_image(key, done), REFS[key][1]
    cmp = compare(out, ref, mask)
    err = cmp["rel_rmse"]
    if key not in ladders:
        ladders[key] = ladder(key, done)
    mc_spp, how = spp_to_error(ladders[key], err)
    mc_wall, mc_cpu = time_model(ladders[key], 1)(mc_spp), time_model(ladders[key], 2)(mc_spp)
    recs = [record(stage_path(s)) for s in chain]
    row = {
        "commit": COMMIT, "method": name, "family": family, "param": param, "reference": key, "res": RES,
        "precompute_wall_s": round(sum(r["wall_s"] for r in recs), 3),
        "precompute_cpu_s": round(sum(r["cpu_s"] for r in recs), 3),
        "stages": " + ".join(f"{s} {record(stage_path(s))['cpu_s']:.1f}" for s in chain),
        "bytes": os.path.getsize(stage_path(model)),
        "relight_ms": round(ms, 4),
        "rel_rmse": err, "mean_ratio": cmp.get("mean_ratio", ""),
        "mc_spp_same_error": round(mc_spp, 1), "mc_wall_s_same_error": round(mc_wall, 3),
        "mc_cpu_s_same_error": round(mc_cpu, 3), "mc_how": how,
        "negative_pixels": negative_pixels(out),
        "direct_rel_rmse": "", "indirect_rel_rmse": "",
    }
    if family.startswith("DTIT"):
        base = out[:-4]
        row["direct_rel_rmse"] = compare(base + ".direct.exr", "assets/refs/cornell_point_direct.exr", mask)["rel_rmse"]
        row["indirect_rel_rmse"] = compare(base + ".indirect.exr", ref, mask, "--minus",
                                           "assets/refs/cornell_point_direct.exr")["rel_rmse"]
    print(f"{name:<16} {row['precompute_cpu_s']:8.1f} s CPU {row['bytes']:>11} B {ms:9.2f} ms/frame "
          f"rel RMSE {err:.4f}  mc-render {mc_wall:.1f} s ({how})", file=sys.stderr, flush=True)
    return row


def negative_pixels(exr):
    try:
        with open(exr + ".json") as f:
            return json.load(f).get("statistics", {}).get("negative_radiance", {}).get("pixels", "")
    except (OSError, ValueError):
        return ""


def machine():
    model = "unknown CPU"
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    with open("/proc/meminfo") as f:
        mem = int(f.readline().split()[1]) / 1048576
    return f"{os.cpu_count()} cores, {model}, {mem:.0f} GiB, {platform.system()} {platform.release()}"


def loadavg():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def git_describe():
    r = subprocess.run(["git", "log", "-1", "--format=%h (%cs)"], capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True)
    return r.stdout.strip() + (" with local changes" if dirty.stdout.strip() else "")


def main():
    global COMMIT
    COMMIT = git_describe()
    os.makedirs(WORK, exist_ok=True)
    started = datetime.datetime.now(datetime.timezone.utc)
    load_start = loadavg()
    t0 = time.monotonic()
    done, ladders, rows, skipped = {}, {}, [], []
    for method in METHODS:
        if not ONLY.search(method[0]):
            continue
        if method[6] and not has_flag(*method[6]):
            skipped.append(f"{method[0]} ({method[6][0]} has no {method[6][1]})")
            continue
        rows.append(measure(method, done, ladders))
    fields = list(rows[0].keys())
    with open(CSV_PATH + ".tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    os.replace(CSV_PATH + ".tmp", CSV_PATH)
    if os.environ.get("SAVE_BEFORE") == "1":
        with open(CSV_PATH) as f, open(BEFORE_CSV + ".tmp", "w") as g:
            g.write(f.read())
        os.replace(BEFORE_CSV + ".tmp", BEFORE_CSV)
    # the mc-render ladders, for the plots and the report
    with open(f"{WORK}/ladders.json", "w") as f:
        json.dump(ladders, f)
    if os.environ.get("NO_REPORT") == "1":
        return
    run = {
        "started": started.strftime("%Y-%m-%d %H:%M UTC"), "minutes": (time.monotonic() - t0) / 60,
        "machine": machine(), "load": f"{load_start} at the start, {loadavg()} at the end",
        "note": NOTE, "res": RES, "threads": THREADS, "ladder": LADDER, "frames": FRAMES, "bin": BIN,
        "commit": COMMIT, "skipped": skipped, "ref2_spp": REF2_SPP,
        "refs": {k: v[3] for k, v in REFS.items()},
        "commands": command_list(done, ladders),
        "stage_cpu_s": sum(r["cpu_s"] for r in RECORDS.values()),
        "stage_wall_s": sum(r["wall_s"] for r in RECORDS.values()),
        "stages_run": len(RAN), "stages_total": len(RECORDS),
    }
    before = read_csv(BEFORE_CSV) if os.path.exists(BEFORE_CSV) else None
    strip = lambda rows: [{k: v for k, v in r.items() if k != "commit"} for r in rows]  # noqa: E731
    if before is not None and strip(read_csv(CSV_PATH)) == strip(before):
        before = None  # this run is the "before": nothing to compare yet
    figs = plots.write_all(rows, before, ladders, FIG_DIR, run)
    write_report(rows, before, run, figs)


def command_list(done, ladders):
    return list(dict.fromkeys(COMMANDS))


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fmt_s(x):
    x = float(x)
    return f"{x:.2f}" if x < 10 else f"{x:.1f}" if x < 100 else f"{x:.0f}"


def fmt_bytes(b):
    b = float(b)
    for unit, div in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= div:
            return f"{b / div:.1f} {unit}"
    return f"{b:.0f} B"


# Issue 14's goals that these references can judge: (label, figure from the rows or None, goal).
def goals(rows):
    by = {r["method"]: r for r in rows}
    e = lambda m: float(by[m]["rel_rmse"]) if m in by else None  # noqa: E731
    ratio = lambda a, b: e(a) / e(b) if e(a) is not None and e(b) else None  # noqa: E731
    ind = lambda m: (float(by[m]["indirect_rel_rmse"])  # noqa: E731
                     if m in by and by[m]["indirect_rel_rmse"] != "" else None)
    pct = lambda v: None if v is None else f"{100 * v:.2f} %"  # noqa: E731
    x = lambda v: None if v is None else f"{v:.2f}×"  # noqa: E731
    return [
        ("one-bounce cube:32 pixel rows (bounces 1) vs bunny_courtyard_onebounce", pct(e("bounces 1")), "≤ 1.5 %"),
        ("Haar K=200 / SH order 14 (196 coefficients), courtyard", x(ratio("haar K=200", "sh:14")), "≤ 0.5×"),
        ("DTIT K=256, relight default of 9 edge samples: total vs cornell_point_full", pct(e("dtit K=256")), "≤ 3 %"),
        ("DTIT K=256, relight default of 9 edge samples: indirect vs full − direct", pct(ind("dtit K=256")), "≤ 8 %"),
        ("Haar rows ranked by rendered error (256 kept, courtyard held out), K=200 / SH-196",
         x(ratio("haar lit-256 K=200", "sh:14")), "≤ 0.5×"),
        ("DTIT 4096 gathers, K=1024, 16 edge samples: total", pct(e("dtit g4096 K=1024 edges 16")), "≤ 3 %"),
        ("DTIT 4096 gathers, K=1024, 16 edge samples: indirect", pct(ind("dtit g4096 K=1024 edges 16")), "≤ 8 %"),
        ("same, connected strata, seen footprints, random transfer pick: total",
         pct(e("dtit g4096 K=1024 edges 16 strata")), "≤ 3 %"),
        ("same, connected strata, seen footprints, random transfer pick: indirect",
         pct(ind("dtit g4096 K=1024 edges 16 strata")), "≤ 8 %"),
        ("negative pixels, sh:14 (no window / best window)",
         " / ".join(str(by[m]["negative_pixels"]) for m in ("sh:14", "sh:14 hann", "sh:14 lanczos") if m in by) or None,
         "fewer with --sh-window"),
    ]


def write_report(rows, before, run, figs):
    L = []
    L.append("# relume: time versus error for every method (`make bench-report`)")
    L.append("")
    L.append(f"Produced by `make bench-report` ({'BIG=1, ' if BIG else ''}{RES}² images), last invocation "
             f"{run['started']}, at commit {run['commit']}.")
    L.append("")
    L.append(f"- Machine: {run['machine']}; load average {run['load']}; tools run with "
             f"`--threads {THREADS}`, binaries from `{BIN}`.")
    if run["note"]:
        L.append(f"- Note: {run['note']}")
    L.append(f"- The {run['stages_total']} stages took {run['stage_wall_s'] / 60:.1f} min wall and "
             f"{run['stage_cpu_s'] / 60:.1f} min CPU in all ({run['stages_run']} run by the last invocation, the "
             "others kept from earlier invocations of the same commands and binaries, with their recorded times).")
    L.append("- Precompute = every stage that builds the model (listed per method below), CPU = user + sys "
             "of the tools (the contention-free figure; wall time is noisy on a shared machine).")
    L.append("- Error = relative RMSE inside the reference's mask (`img-compare`, the 256² reference "
             "box-reduced to the test's resolution). References: "
             + "; ".join(f"`{k}` = {v}" for k, v in run["refs"].items()) + f"; the depth-4 stand-in has "
             f"{run['ref2_spp']} spp.")
    L.append(f"- mc-render to the same error: `mc-render` at {', '.join(map(str, run['ladder']))} spp on the "
             "same scene, map/lights and depth, each timed and compared with the same reference. The spp at the "
             "method's error is interpolated log-log between the two ladder points that bracket it (or "
             "extrapolated along the last three points' slope, marked ›; < : worse than 1 spp), and its time is "
             "the least-squares line time = a + b·spp through the ladder's timings (wall; the CSV has CPU too). "
             "Where a reference is itself noisy (the depth-4 stand-in) its noise floors the ladder.")
    L.append(f"- relight ms/frame: median of {FRAMES} frames (`relight --frames {FRAMES}`), lighting "
             "rotated each frame (environment maps) or the scene's light (DTIT).")
    if run["skipped"]:
        L.append("- Left out (their flag does not exist in these binaries yet): " + ", ".join(run["skipped"]) + ".")
    L.append("")
    L.append("| method | reference | precompute CPU s | precompute wall s | stored bytes | relight ms/frame | "
             "rel RMSE | mc-render wall s to same error (spp) | negative px |")
    L.append("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        mark = "›" if r["mc_how"] == "extrapolated" else "<" if r["mc_how"] == "below first point" else ""
        L.append(f"| {r['method']} | {r['reference']} | {fmt_s(r['precompute_cpu_s'])} | "
                 f"{fmt_s(r['precompute_wall_s'])} | {fmt_bytes(r['bytes'])} | {float(r['relight_ms']):.2f} | "
                 f"{100 * float(r['rel_rmse']):.2f} % | {mark}{fmt_s(r['mc_wall_s_same_error'])} "
                 f"({float(r['mc_spp_same_error']):.0f}) | "
                 f"{r['negative_pixels']} |")
    dt = [r for r in rows if r["direct_rel_rmse"] != ""]
    if dt:
        L.append("")
        L.append("DTIT parts (point light): direct against `cornell_point_direct`, indirect against "
                 "`cornell_point_full` − `cornell_point_direct`: " + "; ".join(
                     f"{r['method']}: direct {100 * float(r['direct_rel_rmse']):.2f} %, indirect "
                     f"{100 * float(r['indirect_rel_rmse']):.2f} %" for r in dt) + ".")
    L.append("")
    L.append("Issue 14's goals that these references judge (computed from the table; the small-source "
             "maps' goals need references this report does not have):")
    L.append("")
    L.append("| goal | this run | target |" + (" before |" if before else ""))
    L.append("| --- | ---: | ---: |" + (" ---: |" if before else ""))
    old_goals = goals(before) if before else None
    for i, (label, value, target) in enumerate(goals(rows)):
        L.append(f"| {label} | {value or 'not measured'} | {target} |"
                 + (f" {old_goals[i][1] or 'not measured'} |" if before else ""))
    L.append("")
    if before:
        old = {r["method"]: r for r in before}
        L.append(f"### Before ({before[0].get('commit', '?')}, `{BEFORE_CSV}`) and after (this run)")
        L.append("")
        L.append("| method | rel RMSE before | after | precompute CPU s before | after | bytes before | after |")
        L.append("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
        for r in rows:
            o = old.get(r["method"])
            if o:
                L.append(f"| {r['method']} | {100 * float(o['rel_rmse']):.2f} % | {100 * float(r['rel_rmse']):.2f} % | "
                         f"{fmt_s(o['precompute_cpu_s'])} | {fmt_s(r['precompute_cpu_s'])} | "
                         f"{fmt_bytes(o['bytes'])} | {fmt_bytes(r['bytes'])} |")
        L.append("")
    L.append("## mc-render ladders")
    L.append("")
    L.append("| reference | " + " | ".join(f"{s} spp" for s in run["ladder"]) + " |")
    L.append("| --- | " + " | ".join("---:" for _ in run["ladder"]) + " |")
    with open(f"{WORK}/ladders.json") as f:
        lad = json.load(f)
    for k, pts in lad.items():
        L.append(f"| {k} | " + " | ".join(f"{100 * p[3]:.2f} % in {fmt_s(p[1])} s" for p in pts) + " |")
    L.append("")
    L.append("## Figures")
    L.append("")
    if before:
        L.append("Filled markers: this run (`bench/results/report.csv`); hollow grey markers joined by a dashed "
                 "line to the same method: `bench/results/report_before.csv` (the branch point's estimators).")
        L.append("")
    for title, path in figs:
        L.append(f"### {title}")
        L.append("")
        L.append(f"![{title}]({os.path.relpath(path, os.path.dirname(REPORT_MD))})")
        L.append("")
    L.append("## Precompute stages per method (CPU s)")
    L.append("")
    for r in rows:
        L.append(f"- {r['method']}: {r['stages']}")
    L.append("")
    L.append("## Commands")
    L.append("")
    L.append(f"Every command this run's figures come from (stage outputs under `{WORK}/`):")
    L.append("")
    L.append("```")
    L += run["commands"]
    L.append("```")
    L.append("")
    with open(REPORT_MD + ".tmp", "w") as f:
        f.write("\n".join(L))
    os.replace(REPORT_MD + ".tmp", REPORT_MD)
    print(f"wrote {REPORT_MD}, {CSV_PATH}, {len(figs)} figures in {FIG_DIR}/", file=sys.stderr)


if __name__ == "__main__":
    main()
