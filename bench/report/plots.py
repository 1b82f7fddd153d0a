"""Hand-written SVG plots of bench-report: log-log scatter panels, one per reference, with each
panel's Pareto front (the methods no other method beats on both axes) and, where a "before" CSV
exists, the branch point's figures as hollow grey markers joined to the same method's new point.
Python's standard library only."""

import html
import math
import os

COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
           "#bcbd22", "#7f7f7f"]
PANEL_W, PANEL_H = 420, 320
MARGIN = dict(left=62, right=14, top=30, bottom=44)


def log_ticks(lo, hi):
    """Powers of ten (and 2, 5 between them when the range is short) inside [lo, hi]."""
    ticks = []
    for e in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1):
        for m in ((1,) if math.log10(hi / lo) > 2.5 else (1, 2, 5)):
            v = m * 10.0 ** e
            if lo <= v <= hi:
                ticks.append(v)
    if len(ticks) < 2:  # a short range (one point): every integer multiple of its decade
        e = math.floor(math.log10(lo))
        ticks = sorted({m * 10.0 ** k for k in (e, e + 1) for m in range(1, 10) if lo <= m * 10.0 ** k <= hi})
    return ticks


def tick_label(v):
    if v >= 1e6:
        return f"{v / 1e6:g}M"
    if v >= 1e3:
        return f"{v / 1e3:g}k"
    return f"{v:g}"


def pareto(points):
    """The non-dominated (x, y) points, by increasing x (smaller is better on both axes)."""
    front, best = [], math.inf
    for x, y in sorted(points):
        if y < best:
            front.append((x, y))
            best = y
    return front


class Panel:
    def __init__(self, ox, oy, title, xs, ys, xlabel, ylabel):
        self.ox, self.oy, self.title = ox, oy, title
        pad = lambda lo, hi: (lo / 1.5, hi * 1.5)  # noqa: E731
        self.x0, self.x1 = pad(min(xs), max(xs))
        self.y0, self.y1 = pad(min(ys), max(ys))
        self.xlabel, self.ylabel = xlabel, ylabel
        self.w = PANEL_W - MARGIN["left"] - MARGIN["right"]
        self.h = PANEL_H - MARGIN["top"] - MARGIN["bottom"]

    def px(self, x, y):
        fx = (math.log(x) - math.log(self.x0)) / (math.log(self.x1) - math.log(self.x0))
        fy = (math.log(y) - math.log(self.y0)) / (math.log(self.y1) - math.log(self.y0))
        return (self.ox + MARGIN["left"] + fx * self.w, self.oy + MARGIN["top"] + (1 - fy) * self.h)

    def frame(self):
        s = []
        l, t = self.ox + MARGIN["left"], self.oy + MARGIN["top"]
        s.append(f'<rect x="{l}" y="{t}" width="{self.w}" height="{self.h}" fill="none" stroke="#444"/>')
        s.append(f'<text x="{l + self.w / 2}" y="{self.oy + 18}" text-anchor="middle" font-size="13" '
                 f'font-weight="bold">{html.escape(self.title)}</text>')
        for v in log_ticks(self.x0, self.x1):
            x, _ = self.px(v, self.y0)
            s.append(f'<line x1="{x:.1f}" y1="{t}" x2="{x:.1f}" y2="{t + self.h}" stroke="#ddd"/>')
            s.append(f'<text x="{x:.1f}" y="{t + self.h + 14}" text-anchor="middle" font-size="10">'
                     f'{tick_label(v)}</text>')
        for v in log_ticks(self.y0, self.y1):
            _, y = self.px(self.x0, v)
            s.append(f'<line x1="{l}" y1="{y:.1f}" x2="{l + self.w}" y2="{y:.1f}" stroke="#ddd"/>')
            s.append(f'<text x="{l - 4}" y="{y + 3:.1f}" text-anchor="end" font-size="10">{100 * v:g} %</text>')
        s.append(f'<text x="{l + self.w / 2}" y="{t + self.h + 32}" text-anchor="middle" font-size="11">'
                 f'{html.escape(self.xlabel)}</text>')
        cy = t + self.h / 2
        s.append(f'<text x="{self.ox + 14}" y="{cy}" text-anchor="middle" font-size="11" '
                 f'transform="rotate(-90 {self.ox + 14} {cy})">{html.escape(self.ylabel)}</text>')
        return s


def family_line(p, pts, stroke, dash):
    """A polyline through a family's points by increasing x (an error-versus-cost curve)."""
    pts = sorted(pts)
    if len(pts) < 2:
        return []
    d = " ".join(f"{'M' if j == 0 else 'L'}{p.px(x, y)[0]:.1f},{p.px(x, y)[1]:.1f}" for j, (x, y) in enumerate(pts))
    return [f'<path d="{d}" fill="none" stroke="{stroke}" stroke-width="1" opacity="0.6"'
            + (f' stroke-dasharray="{dash}"' if dash else "") + "/>"]


def scatter_svg(path, title, rows, before, xkey, xlabel, curves=None, join_families=False):
    """One panel per reference: y = rel RMSE, x = rows[xkey]; curves: {reference: [(x, y)]} drawn
    as a grey line (mc-render's ladder); families: each family's points joined (before: dashed)."""
    refs = list(dict.fromkeys(r["reference"] for r in rows))
    families = list(dict.fromkeys(r["family"] for r in rows + (before or [])))
    colour = {f: COLOURS[i % len(COLOURS)] for i, f in enumerate(families)}
    cols = min(2, len(refs))
    nrows = math.ceil(len(refs) / cols)
    legend_h = 18 * math.ceil(len(families) / 4) + 26
    W, H = cols * PANEL_W, nrows * PANEL_H + legend_h + 24
    s = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif">',
         f'<rect width="{W}" height="{H}" fill="white"/>',
         f'<text x="{W / 2}" y="18" text-anchor="middle" font-size="15">{html.escape(title)}</text>']
    for i, ref in enumerate(refs):
        pts = [(float(r[xkey]), float(r["rel_rmse"]), r) for r in rows if r["reference"] == ref]
        old = {r["method"]: (float(r[xkey]), float(r["rel_rmse"]), r) for r in (before or [])
               if r["reference"] == ref and float(r[xkey]) > 0 and float(r["rel_rmse"]) > 0}
        curve = (curves or {}).get(ref, [])
        xs = [p[0] for p in pts] + [p[0] for p in old.values()] + [c[0] for c in curve]
        ys = [p[1] for p in pts] + [p[1] for p in old.values()] + [c[1] for c in curve]
        xs, ys = [max(x, 1e-6) for x in xs], [max(y, 1e-6) for y in ys]
        p = Panel((i % cols) * PANEL_W, 24 + (i // cols) * PANEL_H, ref, xs, ys, xlabel, "rel RMSE (mask)")
        s += p.frame()
        if curve:
            d = " ".join(f"{'M' if j == 0 else 'L'}{p.px(x, y)[0]:.1f},{p.px(x, y)[1]:.1f}"
                         for j, (x, y) in enumerate(sorted(curve)))
            s.append(f'<path d="{d}" fill="none" stroke="#888" stroke-width="1.5"/>')
            x, y = p.px(*sorted(curve)[-1])
            s.append(f'<text x="{x - 4:.1f}" y="{y + 13:.1f}" text-anchor="end" font-size="10" fill="#666">'
                     f'mc-render</text>')
        if join_families:
            for fam in dict.fromkeys(r["family"] for _, _, r in pts):
                s += family_line(p, [(max(x, 1e-6), y) for x, y, r in pts if r["family"] == fam], colour[fam], None)
                s += family_line(p, [(max(x, 1e-6), y) for x, y, r in old.values() if r["family"] == fam],
                                 "#999", "3,2")
        front = pareto([(x, y) for x, y, _ in pts if x > 0])
        if len(front) > 1:
            d = ""
            for j, (x, y) in enumerate(front):  # staircase: the best error reachable at each x
                X, Y = p.px(x, y)
                d += f"M{X:.1f},{Y:.1f}" if j == 0 else f"H{X:.1f}V{Y:.1f}"
            s.append(f'<path d="{d}" fill="none" stroke="#000" stroke-dasharray="2,2" stroke-width="1"/>')
        for name, (x, y, r) in old.items():
            X, Y = p.px(max(x, 1e-6), max(y, 1e-6))
            s.append(f'<circle cx="{X:.1f}" cy="{Y:.1f}" r="4" fill="none" stroke="#999" stroke-width="1.2">'
                     f'<title>before: {html.escape(name)}</title></circle>')
            new = [q for q in pts if q[2]["method"] == name]
            if new:
                X2, Y2 = p.px(max(new[0][0], 1e-6), new[0][1])
                s.append(f'<line x1="{X:.1f}" y1="{Y:.1f}" x2="{X2:.1f}" y2="{Y2:.1f}" stroke="#999" '
                         f'stroke-dasharray="3,2"/>')
        for x, y, r in pts:
            X, Y = p.px(max(x, 1e-6), y)
            c = colour[r["family"]]
            s.append(f'<circle cx="{X:.1f}" cy="{Y:.1f}" r="4" fill="{c}"><title>{html.escape(r["method"])}: '
                     f'{x:g}, {100 * y:.2f} %</title></circle>')
            s.append(f'<text x="{X + 5:.1f}" y="{Y - 4:.1f}" font-size="9" fill="{c}">'
                     f'{html.escape(r["method"])}</text>')
    ly = 24 + nrows * PANEL_H + 10
    for j, f in enumerate(families):
        x, y = 20 + (j % 4) * (W - 40) / 4, ly + 18 * (j // 4)
        s.append(f'<circle cx="{x}" cy="{y}" r="4" fill="{colour[f]}"/>')
        s.append(f'<text x="{x + 8}" y="{y + 4}" font-size="11">{html.escape(f)}</text>')
    note = "dotted staircase: Pareto front (lower-left is better)"
    if join_families:
        note += "; thin lines join a family's points"
    if curves:
        note += "; grey line: mc-render's spp ladder"
    if before:
        note += "; hollow grey: before (report_before.csv)"
    s.append(f'<text x="20" y="{H - 8}" font-size="10" fill="#444">{html.escape(note)}</text>')
    s.append("</svg>")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(s) + "\n")
    os.replace(path + ".tmp", path)


def write_all(rows, before, ladders, fig_dir, run):
    """The report's three plots; returns [(title, path)]."""
    figs = []
    res = f"{run['res']}²"
    spec = [
        ("pareto_relight", f"Relight time versus error ({res})", "relight_ms", "relight ms/frame (median)", None,
         False),
        ("pareto_storage", f"Storage versus error ({res})", "bytes", "stored bytes (model files)", None, False),
        ("error_precompute", f"Error versus precompute time ({res})", "precompute_cpu_s",
         "precompute CPU s (user + sys); mc-render: CPU s per image",
         {k: [(p[2], p[3]) for p in pts] for k, pts in ladders.items()}, True),
    ]
    for name, title, xkey, xlabel, curves, join_families in spec:
        path = os.path.join(fig_dir, name + ".svg")
        scatter_svg(path, title, rows, before, xkey, xlabel, curves, join_families)
        figs.append((title, path))
    return figs
