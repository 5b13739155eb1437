#!/usr/bin/env bash
# Geometry-only bakes of generated relief grids (issue 20): peak RSS, wall and CPU time, the stage
# split, and the peak RSS of each stage (VmRSS sampled every 0.1 s), one table row per size.
#   tests/bench/stream_bench.sh BUILD_DIR WORK_DIR "10000000 50000000 100000000 200000000"
# Each input is generated into WORK_DIR, baked into WORK_DIR/out/ under /usr/bin/time -v, and
# deleted with its output before the next size (a 200M grid is ~4 GB as binary PLY).
set -euo pipefail
build=${1:?build dir}
work=${2:?work dir}
sizes=${3:-"10000000 50000000 100000000"}
bake="$build/bin/patina-bake"
mkdir -p "$work/out"
echo '{"version":1,"kind":"object","units":"mm","effects":{}}' > "$work/geom.json"
printf '| triangles | wall s | CPU s (user+sys) | peak RSS MiB | ingest / buildHierarchy / encodePatches / publish s | peak RSS per stage MiB | nodes | model MB |\n'
printf '|---:|---:|---:|---:|---|---|---:|---:|\n'
for n in $sizes; do
  mesh="$work/relief_$n.ply"
  "$bake" generate --kind relief --triangles "$n" --seed 1 --out "$mesh" > /dev/null
  python3 - "$n" "$bake" "$mesh" "$work" <<'PY'
import json, os, re, subprocess, sys, time
n, bake, mesh, work = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
out = os.path.join(work, "out", "relief_%d" % n)
timing = os.path.join(work, "time_%d.txt" % n)
cmd = ["/usr/bin/time", "-v", "-o", timing, bake, "bake", "--mesh", mesh, "--scene",
       os.path.join(work, "geom.json"), "--out", out, "--quiet"]
start = time.monotonic()
proc = subprocess.Popen(cmd, stdout=subprocess.PIPE)
samples = []  # (seconds since start, VmRSS KiB) of the bake (time's child)
child = None
while proc.poll() is None:
    try:
        if child is None:
            kids = open("/proc/%d/task/%d/children" % (proc.pid, proc.pid)).read().split()
            child = int(kids[0]) if kids else None
        if child is not None:
            for line in open("/proc/%d/status" % child):
                if line.startswith("VmRSS:"):
                    samples.append((time.monotonic() - start, int(line.split()[1])))
    except (OSError, ValueError, IndexError):
        pass
    time.sleep(0.1)
report = json.loads(proc.stdout.read())
t = open(timing).read()
def field(name):
    return re.search(re.escape(name) + r":\s*(.+)", t).group(1).strip()
parts = [float(p) for p in field("Elapsed (wall clock) time (h:mm:ss or m:ss)").split(":")]
wall = sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
cpu = float(field("User time (seconds)")) + float(field("System time (seconds)"))
rss = int(field("Maximum resident set size (kbytes)")) / 1024
names = ("ingest", "buildHierarchy", "encodePatches", "publish")
stages = {s["name"]: s for s in report["stages"]}
split = " / ".join("%.1f" % stages[k]["seconds"] for k in names)
# Stage intervals: the process start-up before ingest is counted with ingest.
peaks, at = [], 0.0
for i, k in enumerate(names):
    end = at + stages[k]["seconds"] if i + 1 < len(names) else float("inf")
    inside = [kb for (s, kb) in samples if (i == 0 or s >= at) and s < end]
    peaks.append("%.0f" % (max(inside) / 1024) if inside else "-")
    at = end
size = sum(os.path.getsize(os.path.join(out, f)) for f in os.listdir(out))
print("| %s | %.1f | %.1f | %.0f | %s | %s | %d | %.1f |" % (f"{n:,}", wall, cpu, rss, split, " / ".join(peaks),
      stages["buildHierarchy"]["metrics"]["nodes"], size / 1e6), flush=True)
PY
  rm -rf "$mesh" "$work/out/relief_$n"
done
