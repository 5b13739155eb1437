#!/usr/bin/env python3
"""Plots `hierarchy_bench accuracy` output (its JSON line) as an SVG without third-party
packages: bytes per input triangle and max position error (fraction of the bounding-box
diagonal, log scale) against position bits, one line per Draco level.
usage: hierarchy_plot.py accuracy.txt docs/hierarchy_accuracy.svg"""
import json
import math
import sys

rows = None
for line in open(sys.argv[1]):
    if line.startswith("JSON "):
        rows = json.loads(line[5:])
if rows is None:
    sys.exit("no JSON line in " + sys.argv[1])

W, H, M = 460, 300, 55
colors = {1: "#1b9e77", 4: "#d95f02", 7: "#7570b3", 10: "#e7298a"}
bits = sorted({r["bits"] for r in rows})
levels = sorted({r["level"] for r in rows})


def panel(x0, title, key, log, ylabel):
    vals = [r[key] for r in rows]
    lo, hi = (min(vals), max(vals))
    if log:
        lo, hi = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    else:
        lo, hi = 0, math.ceil(hi)
    def X(b):
        return x0 + M + (b - bits[0]) / (bits[-1] - bits[0]) * (W - 2 * M)
    def Y(v):
        t = (math.log10(v) - lo) / (hi - lo) if log else (v - lo) / (hi - lo)
        return H - M - t * (H - 2 * M)
    out = [f'<text x="{x0 + W / 2}" y="22" text-anchor="middle" font-size="14">{title}</text>',
           f'<line x1="{x0 + M}" y1="{H - M}" x2="{x0 + W - M}" y2="{H - M}" stroke="black"/>',
           f'<line x1="{x0 + M}" y1="{M}" x2="{x0 + M}" y2="{H - M}" stroke="black"/>',
           f'<text x="{x0 + W / 2}" y="{H - 15}" text-anchor="middle" font-size="12">position bits</text>',
           f'<text x="{x0 + 14}" y="{H / 2}" text-anchor="middle" font-size="12" transform="rotate(-90 {x0 + 14} {H / 2})">{ylabel}</text>']
    for b in bits:
        out.append(f'<text x="{X(b)}" y="{H - M + 16}" text-anchor="middle" font-size="11">{b}</text>')
    ticks = [10 ** e for e in range(lo, hi + 1)] if log else range(lo, hi + 1)
    for t in ticks:
        label = f"1e{int(math.log10(t))}" if log else str(t)
        out.append(f'<text x="{x0 + M - 5}" y="{Y(t) + 4}" text-anchor="end" font-size="11">{label}</text>')
        out.append(f'<line x1="{x0 + M}" y1="{Y(t)}" x2="{x0 + W - M}" y2="{Y(t)}" stroke="#ddd"/>')
    for lv in levels:
        pts = " ".join(f"{X(r['bits']):.1f},{Y(r[key]):.1f}" for r in rows if r["level"] == lv)
        out.append(f'<polyline points="{pts}" fill="none" stroke="{colors.get(lv, "black")}" stroke-width="2"/>')
    return out


svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * W}" height="{H + 20}" font-family="sans-serif">',
       '<rect width="100%" height="100%" fill="white"/>']
svg += panel(0, "Chunk size (igea, all nodes)", "bytesPerInputTriangle", False, "bytes / input triangle")
svg += panel(W, "Max position error (finest level)", "maxOverDiagonal", True, "error / bbox diagonal")
for i, lv in enumerate(levels):
    svg.append(f'<rect x="{W - 150}" y="{M + 16 * i - 9}" width="12" height="4" fill="{colors.get(lv, "black")}"/>')
    svg.append(f'<text x="{W - 132}" y="{M + 16 * i - 3}" font-size="11">Draco level {lv}</text>')
svg.append("</svg>")
open(sys.argv[2], "w").write("\n".join(svg) + "\n")
