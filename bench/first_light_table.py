#!/usr/bin/env python3
"""Table for bench/results/first-light.csv (plain Python, no dependencies).

mc-render's error falls as a/sqrt(spp) (Monte Carlo); `a` and the seconds per spp are fitted
from its rows, so the time mc-render needs to reach a PRT image's error is
t(e) = (a/e)^2 * seconds_per_spp. The speed-up is that time over relight's ms/frame.
"""
import csv
import math
import sys

rows = list(csv.DictReader(open(sys.argv[1])))
mc = [r for r in rows if r["kind"] == "mc-render"]
prt = [r for r in rows if r["kind"] != "mc-render"]

# least squares in log space for error = a / sqrt(spp), using spp >= 4 (past the 1-spp outliers)
pts = [(int(r["spp"]), float(r["rel_rmse_vs_mc"]), float(r["precompute_s"])) for r in mc]
fit = [p for p in pts if p[0] >= 4] or pts
log_a = sum(math.log(e) + 0.5 * math.log(s) for s, e, _ in fit) / len(fit)
a = math.exp(log_a)
sec_per_spp = sum(t for _, _, t in fit) / sum(s for s, _, _ in fit)

print(f"mc-render: rel RMSE ≈ {a:.3f}/sqrt(spp), {sec_per_spp*1000:.1f} ms per spp per image")
hdr = ("basis", "precomp s", "Mrays/s/core", "peak MB", "relight ms", "(proj+synth)", "relRMSE mc",
       "relRMSE Mitsuba", "mc s same err", "speed-up")
print("{:<9} {:>9} {:>12} {:>8} {:>10} {:>15} {:>10} {:>15} {:>13} {:>9}".format(*hdr))
for r in prt:
    e = float(r["rel_rmse_vs_mc"])
    t_mc = (a / e) ** 2 * sec_per_spp
    total = float(r["relight_total_ms"])
    print("{:<9} {:>9.1f} {:>12.2f} {:>8.0f} {:>10.2f} {:>15} {:>10.4f} {:>15.4f} {:>13.2f} {:>8.0f}x".format(
        f"{r['kind']}:{r['param']}", float(r["precompute_s"]), float(r["rays_per_s_per_core"]) / 1e6,
        float(r["precompute_peak_mb"]), total,
        f"{float(r['relight_proj_ms']):.1f}+{float(r['relight_synth_ms']):.1f}", e,
        float(r["rel_rmse_vs_mitsuba"]), t_mc, t_mc * 1000 / total))
