#!/usr/bin/env python3
"""Error vs rays vs seconds plot for the lighting bakes, as SVG with no dependencies.

usage: tests/bench/lighting_plot.py CURVES.csv docs/lighting-error-vs-time.svg
CSV rows (from `lighting_bench curves --csv`): mesh,kind,rays|bounces,err_a,err_b,seconds
  kind ao:     err_a = RMS error vs the 4096-ray reference, err_b = max error
  kind sh1/sh2: err_a = RMS Monte-Carlo error (raking light), err_b = RMS truncation error
  kind bounce: err_a = RMS change vs 3 bounces, err_b = max change
Left panel: RMS error vs whole-mesh seconds (log-log), one polyline per mesh and kind, points
labelled with rays per vertex. Right panel: AO RMS error vs rays with the k^-0.5 iid bound.
"""
import csv
import math
import sys

rows = list(csv.reader(open(sys.argv[1])))
out = sys.argv[2]
W, H, M = 980, 440, 60
panel_w = (W - 3 * M) / 2
colors = {"ao": "#1f77b4", "sh1": "#2ca02c", "sh2": "#d62728", "bounce": "#9467bd"}
dashes = {}
series = {}
for mesh, kind, k, a, b, secs in rows:
    series.setdefault((mesh, kind), []).append((int(k), float(a), float(b), float(secs)))
meshes = sorted({m for m, _ in series})
for i, m in enumerate(meshes):
    dashes[m] = "" if i == 0 else "6,4"


def lx(v, lo, hi, x0, w):
    return x0 + (math.log10(v) - math.log10(lo)) / (math.log10(hi) - math.log10(lo)) * w


def ly(v, lo, hi):
    return M + (1 - (math.log10(v) - math.log10(lo)) / (math.log10(hi) - math.log10(lo))) * (H - 2 * M)


svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="11">',
       f'<rect width="{W}" height="{H}" fill="white"/>']


def axes(x0, xlo, xhi, ylo, yhi, xlabel, ylabel, title):
    svg.append(f'<rect x="{x0}" y="{M}" width="{panel_w}" height="{H - 2 * M}" fill="none" stroke="#444"/>')
    svg.append(f'<text x="{x0 + panel_w / 2}" y="{M - 12}" text-anchor="middle" font-size="13">{title}</text>')
    svg.append(f'<text x="{x0 + panel_w / 2}" y="{H - 18}" text-anchor="middle">{xlabel}</text>')
    svg.append(f'<text x="{x0 - 42}" y="{H / 2}" text-anchor="middle" transform="rotate(-90 {x0 - 42} {H / 2})">{ylabel}</text>')
    for e in range(math.floor(math.log10(xlo)), math.ceil(math.log10(xhi)) + 1):
        for f in (1, 2, 5):
            v = f * 10 ** e
            if xlo <= v <= xhi:
                x = lx(v, xlo, xhi, x0, panel_w)
                svg.append(f'<line x1="{x}" y1="{M}" x2="{x}" y2="{H - M}" stroke="#eee"/>')
                svg.append(f'<text x="{x}" y="{H - M + 14}" text-anchor="middle">{v:g}</text>')
    for e in range(math.floor(math.log10(ylo)), math.ceil(math.log10(yhi)) + 1):
        for f in (1, 2, 5):
            v = f * 10 ** e
            if ylo <= v <= yhi:
                y = ly(v, ylo, yhi)
                svg.append(f'<line x1="{x0}" y1="{y}" x2="{x0 + panel_w}" y2="{y}" stroke="#eee"/>')
                svg.append(f'<text x="{x0 - 4}" y="{y + 4}" text-anchor="end">{v:g}</text>')


# Left: error vs seconds.
x0 = M
pts = [(s, a) for (m, kind), v in series.items() if kind != "bounce" for (_, a, _, s) in v if a > 0]
xlo, xhi = min(p[0] for p in pts) / 1.5, max(p[0] for p in pts) * 1.5
ylo, yhi = min(p[1] for p in pts) / 1.5, max(p[1] for p in pts) * 1.5
axes(x0, xlo, xhi, ylo, yhi, "seconds, whole mesh (2 shared cores)", "RMS error", "error vs time")
legend_y = M + 10
for (mesh, kind), v in sorted(series.items()):
    if kind == "bounce":
        continue
    v = sorted(v)
    path = " ".join(f"{lx(s, xlo, xhi, x0, panel_w):.1f},{ly(a, ylo, yhi):.1f}" for (_, a, _, s) in v)
    svg.append(f'<polyline points="{path}" fill="none" stroke="{colors[kind]}" stroke-width="1.6" stroke-dasharray="{dashes[mesh]}"/>')
    for (k, a, _, s) in v:
        x, y = lx(s, xlo, xhi, x0, panel_w), ly(a, ylo, yhi)
        svg.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="2.5" fill="{colors[kind]}"/>')
        svg.append(f'<text x="{x + 4:.1f}" y="{y - 4:.1f}" font-size="9" fill="#555">{k}</text>')
    name = {"ao": "AO", "sh1": "SH order 1 (raking light)", "sh2": "SH order 2 (raking light)"}[kind]
    svg.append(f'<line x1="{x0 + panel_w - 200}" y1="{legend_y}" x2="{x0 + panel_w - 176}" y2="{legend_y}" stroke="{colors[kind]}" stroke-width="1.6" stroke-dasharray="{dashes[mesh]}"/>')
    svg.append(f'<text x="{x0 + panel_w - 172}" y="{legend_y + 4}">{mesh}: {name}</text>')
    legend_y += 14

# Right: AO error vs rays with the iid bound.
x0 = 2 * M + panel_w
ao = [(k, a) for (m, kind), v in series.items() if kind == "ao" for (k, a, _, _) in v]
xlo, xhi = 6, 1400
ylo, yhi = min(a for _, a in ao) / 2, 0.5 / math.sqrt(6) * 1.2
axes(x0, xlo, xhi, ylo, yhi, "rays per vertex", "RMS error vs 4096-ray reference", "AO convergence")
bound = " ".join(f"{lx(k, xlo, xhi, x0, panel_w):.1f},{ly(0.5 / math.sqrt(k), ylo, yhi):.1f}" for k in (6, 16, 64, 256, 1024, 1400))
svg.append(f'<polyline points="{bound}" fill="none" stroke="#999" stroke-dasharray="2,3"/>')
svg.append(f'<text x="{x0 + 8}" y="{ly(0.5 / math.sqrt(8), ylo, yhi) - 6:.1f}" fill="#777">iid bound 0.5/sqrt(k)</text>')
legend_y = M + 10
for (mesh, kind), v in sorted(series.items()):
    if kind != "ao":
        continue
    v = sorted(v)
    path = " ".join(f"{lx(k, xlo, xhi, x0, panel_w):.1f},{ly(a, ylo, yhi):.1f}" for (k, a, _, _) in v)
    svg.append(f'<polyline points="{path}" fill="none" stroke="{colors[kind]}" stroke-width="1.6" stroke-dasharray="{dashes[mesh]}"/>')
    for (k, a, _, _) in v:
        svg.append(f'<circle cx="{lx(k, xlo, xhi, x0, panel_w):.1f}" cy="{ly(a, ylo, yhi):.1f}" r="2.5" fill="{colors[kind]}"/>')
    # fitted exponent
    ks = [math.log(k) for (k, _, _, _) in v]
    es = [math.log(a) for (_, a, _, _) in v]
    n = len(ks)
    slope = (n * sum(x * y for x, y in zip(ks, es)) - sum(ks) * sum(es)) / (n * sum(x * x for x in ks) - sum(ks) ** 2)
    svg.append(f'<line x1="{x0 + panel_w - 200}" y1="{legend_y}" x2="{x0 + panel_w - 176}" y2="{legend_y}" stroke="{colors[kind]}" stroke-width="1.6" stroke-dasharray="{dashes[mesh]}"/>')
    svg.append(f'<text x="{x0 + panel_w - 172}" y="{legend_y + 4}">{mesh}: error ~ k^{slope:.2f}</text>')
    legend_y += 14
svg.append("</svg>")
open(out, "w").write("\n".join(svg))
print("wrote", out)
