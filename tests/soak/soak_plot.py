#!/usr/bin/env python3
"""Plots a soak_test CSV (tests/soak/soak_test.cpp --csv) as an SVG without third-party
packages: four panels against time — RSS (server, workers), open descriptors, threads, and the
viewers' p99 latency (HTTP, WebSocket) — with the warm-up shaded and, for each line, the median
of the first and the last quarter after warm-up.
usage: soak_plot.py soak.csv docs/soak.svg [--warmup-seconds S] [--title TEXT]"""
import csv
import statistics
import sys

args = sys.argv[1:]
if len(args) < 2:
    sys.exit(__doc__)
src, dst = args[0], args[1]
warmup = None
title = "soak"
i = 2
while i < len(args):
    if args[i] == "--warmup-seconds":
        warmup = float(args[i + 1])
        i += 2
    elif args[i] == "--title":
        title = args[i + 1]
        i += 2
    else:
        sys.exit("unknown argument " + args[i])

rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(open(src))]
if len(rows) < 4:
    sys.exit(src + ": too few rows")
t = [r["t_s"] / 60 for r in rows]
if warmup is None:
    warmup = min(180.0, rows[-1]["t_s"] / 3)

panels = [
    ("resident set (MiB)", [("server", "server_rss_kb", 1 / 1024, "#1b9e77"), ("workers (sum)", "workers_rss_kb", 1 / 1024, "#d95f02")]),
    ("open descriptors", [("server", "server_fds", 1, "#1b9e77"), ("workers (sum)", "workers_fds", 1, "#d95f02")]),
    ("threads", [("server", "server_threads", 1, "#1b9e77"), ("workers (sum)", "workers_threads", 1, "#d95f02")]),
    ("p99 latency (ms)", [("HTTP", "http_p99_ms", 1, "#7570b3"), ("WebSocket chunk", "ws_p99_ms", 1, "#e7298a")]),
]
W, H, M = 520, 260, 60


def quarters(key, scale):
    after = [r[key] * scale for r in rows if r["t_s"] > warmup]
    q = max(1, len(after) // 4)
    return statistics.median(after[:q]), statistics.median(after[-q:])


def panel(x0, y0, name, lines):
    vals = [r[key] * scale for _, key, scale, _ in lines for r in rows]
    hi = max(vals) * 1.1 or 1
    lo = 0
    tmax = t[-1]

    def X(v):
        return x0 + M + v / tmax * (W - 2 * M)

    def Y(v):
        return y0 + H - M + 10 - (v - lo) / (hi - lo) * (H - 2 * M)

    out = [f'<text x="{x0 + W / 2}" y="{y0 + 20}" text-anchor="middle" font-size="14">{name}</text>',
           f'<rect x="{X(0)}" y="{Y(hi)}" width="{X(warmup / 60) - X(0)}" height="{Y(lo) - Y(hi)}" fill="#f0f0f0"/>',
           f'<line x1="{X(0)}" y1="{Y(lo)}" x2="{X(tmax)}" y2="{Y(lo)}" stroke="black"/>',
           f'<line x1="{X(0)}" y1="{Y(lo)}" x2="{X(0)}" y2="{Y(hi)}" stroke="black"/>',
           f'<text x="{x0 + W / 2}" y="{y0 + H - 12}" text-anchor="middle" font-size="11">minutes (warm-up shaded)</text>']
    for k in range(5):
        v = lo + (hi - lo) * k / 4
        out.append(f'<text x="{X(0) - 5}" y="{Y(v) + 4}" text-anchor="end" font-size="10">{v:.0f}</text>')
        out.append(f'<line x1="{X(0)}" y1="{Y(v)}" x2="{X(tmax)}" y2="{Y(v)}" stroke="#ddd"/>')
    step = max(1, int(tmax / 6))
    m = 0
    while m <= tmax:
        out.append(f'<text x="{X(m)}" y="{Y(lo) + 14}" text-anchor="middle" font-size="10">{m}</text>')
        m += step
    for n, (label, key, scale, color) in enumerate(lines):
        pts = " ".join(f"{X(tt):.1f},{Y(r[key] * scale):.1f}" for tt, r in zip(t, rows))
        out.append(f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-width="1.5"/>')
        first, last = quarters(key, scale)
        change = (last - first) / first * 100 if first else 0
        out.append(f'<rect x="{x0 + M + 8}" y="{y0 + 32 + 14 * n}" width="12" height="4" fill="{color}"/>')
        out.append(f'<text x="{x0 + M + 24}" y="{y0 + 37 + 14 * n}" font-size="10">{label}: '
                   f'{first:.1f} → {last:.1f} ({change:+.1f} %)</text>')
    return out


svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * W}" height="{2 * H + 40}" font-family="sans-serif">',
       '<rect width="100%" height="100%" fill="white"/>',
       f'<text x="{W}" y="22" text-anchor="middle" font-size="15">{title}</text>']
for n, (name, lines) in enumerate(panels):
    svg += panel((n % 2) * W, 30 + (n // 2) * H, name, lines)
svg.append("</svg>")
open(dst, "w").write("\n".join(svg) + "\n")
