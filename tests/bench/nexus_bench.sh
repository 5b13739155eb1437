#!/usr/bin/env bash
# Patina's geometry-only bake against Nexus (nxsbuild + nxscompress) on the same generated grids,
# side by side in one run: the two alternate, REPEATS times each per size, and the table reports
# medians and the ratio of the medians (the machine is shared; alternating keeps both under the
# same load). Numbers go to docs/benchmarks.md with this command line.
#
# usage: tests/bench/nexus_bench.sh NEXUS_SRC [BUILD_DIR] [SIZES] [REPEATS]
#   NEXUS_SRC  a folder holding `nexus/` (github.com/cnr-isti-vclab/nexus, with its `src/corto`
#              submodule: github.com/cnr-isti-vclab/corto) and `vcglib/` (github.com/cnr-isti-vclab/vcglib,
#              branch devel) checked out side by side, as nexus's CMakeLists expects. The peer is
#              built there from that source (Release, its defaults: OpenMP, 4 workers) into
#              NEXUS_SRC/build unless it is already built; its commits are printed with the table.
#              Needs Qt 5 (Debian qtbase5-dev) for nxsbuild.
#   BUILD_DIR  Patina's build (default: build/); patina-bake from BUILD_DIR/bin
#   SIZES      triangle counts, comma-separated (default 1000000,4000000,10000000)
#   REPEATS    runs of each per size (default 3)
# Environment: WORK (default /tmp/patina-nexus-bench; grids are kept there between runs).
set -euo pipefail

nexus_src="$(cd "${1:?usage: nexus_bench.sh NEXUS_SRC [BUILD_DIR] [SIZES] [REPEATS]}" && pwd)"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="$(cd "${2:-$root/build}" && pwd)"
IFS=, read -r -a sizes <<< "${3:-1000000,4000000,10000000}"
repeats="${4:-3}"
work="${WORK:-/tmp/patina-nexus-bench}"
bake="$build/bin/patina-bake"
mkdir -p "$work"

for cmd in cmake ninja /usr/bin/time python3 "$bake"; do
  command -v "$cmd" >/dev/null || { echo "nexus_bench: needs $cmd" >&2; exit 1; }
done
[ -d "$nexus_src/nexus" ] && [ -d "$nexus_src/vcglib" ] ||
  { echo "nexus_bench: $nexus_src must hold nexus/ and vcglib/ side by side" >&2; exit 1; }

nb="$nexus_src/build/src"
if [ ! -x "$nb/nxsbuild/nxsbuild" ] || [ ! -x "$nb/nxsedit/nxscompress" ]; then
  dpkg-query -W -f='${Status}' qtbase5-dev 2>/dev/null | grep -q "ok installed" ||
    { echo "nexus_bench: nxsbuild needs Qt 5: apt-get install qtbase5-dev" >&2; exit 1; }
  echo "nexus_bench: building Nexus in $nexus_src/build" >&2
  cmake -S "$nexus_src/nexus" -B "$nexus_src/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_NXS_VIEW=OFF >/dev/null
  ninja -C "$nexus_src/build" nxsbuild nxscompress >/dev/null
fi

# run TAG CMD...: one timed run; appends "TAG wall cpu rss_kib" to $work/runs.txt.
run() {
  local tag="$1"
  shift
  /usr/bin/time -f "%e %U %S %M" -o "$work/time.txt" "$@" >"$work/run.out" 2>"$work/run.err" ||
    { echo "nexus_bench: $tag failed: $*" >&2; tail -5 "$work/run.err" >&2; exit 1; }
  read -r wall user sys rss < "$work/time.txt"
  # The 1-minute load average as the run ends: the box is shared, and Nexus's 4 workers take a
  # larger share of a loaded machine than Patina's one per core, so wall ratios move with it.
  echo "$tag $wall $(python3 -c "print($user + $sys)") $rss $(cut -d' ' -f1 /proc/loadavg)" >> "$work/runs.txt"
}

echo '{"version":1,"kind":"object","units":"mm","effects":{}}' > "$work/geom.json"
: > "$work/runs.txt"
for n in "${sizes[@]}"; do
  grid="$work/grid_$n.ply"
  [ -f "$grid" ] || "$bake" generate --kind grid --triangles "$n" --seed 1 --out "$grid" >/dev/null
  for ((r = 0; r < repeats; ++r)); do
    rm -f "$work/out.sqlite" "$work/out.nxs" "$work/out.nxz"
    run "patina/$n" "$bake" bake --mesh "$grid" --scene "$work/geom.json" --out "$work/out.sqlite"
    cp "$work/run.out" "$work/patina_$n.json"
    run "nxsbuild/$n" "$nb/nxsbuild/nxsbuild" "$grid" -o "$work/out.nxs"
    run "nxscompress/$n" "$nb/nxsedit/nxscompress" "$work/out.nxs" -o "$work/out.nxz"
    sizes_line="$(stat -c %s "$work/out.sqlite") $(stat -c %s "$work/out.nxz")"
  done
  echo "bytes/$n $sizes_line" >> "$work/runs.txt"
done

echo "Nexus: nexus $(git -C "$nexus_src/nexus" rev-parse --short HEAD), vcglib $(git -C "$nexus_src/vcglib" rev-parse --short HEAD) ($(git -C "$nexus_src/vcglib" rev-parse --abbrev-ref HEAD)), corto $(git -C "$nexus_src/nexus/src/corto" rev-parse --short HEAD); Patina $(git -C "$root" describe --always --dirty)"
python3 - "$work/runs.txt" "$repeats" <<'EOF'
import collections, statistics, sys
runs = collections.defaultdict(list)
size = {}
for line in open(sys.argv[1]):
    f = line.split()
    kind, n = f[0].split("/")
    if kind == "bytes":
        size[int(n)] = (int(f[1]), int(f[2]))
    else:
        runs[(kind, int(n))].append((float(f[1]), float(f[2]), int(f[3]), float(f[4]) if len(f) > 4 else -1.0))
print(f"medians of {sys.argv[2]} alternating runs each; wall and CPU (user+sys) seconds, peak RSS")
print("| input (grid) | Patina wall | Patina CPU | Patina peak RSS | nxsbuild + nxscompress wall | Nexus CPU | Nexus peak RSS | Patina file / .nxz | speed-up (wall) | speed-up (CPU) |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
per_run = []
loads = []
for n in sorted({n for _, n in runs}):
    p = runs[("patina", n)]
    b = runs[("nxsbuild", n)]
    c = runs[("nxscompress", n)]
    pw = statistics.median(r[0] for r in p)
    pc = statistics.median(r[1] for r in p)
    pr = max(r[2] for r in p)
    nw = statistics.median(x[0] + y[0] for x, y in zip(b, c))
    nc = statistics.median(x[1] + y[1] for x, y in zip(b, c))
    nr = max(max(x[2], y[2]) for x, y in zip(b, c))
    ps, ns = size[n]
    print(f"| {n/1e6:g}M | {pw:.2f} s | {pc:.2f} s | {pr/1024:.0f} MiB | {nw:.2f} s | {nc:.2f} s | {nr/1024:.0f} MiB | "
          f"{ps/1e6:.2f} / {ns/1e6:.2f} MB | {nw/pw:.2f}× | {nc/pc:.2f}× |")
    per_run.append(f"{n/1e6:g}M: " + ", ".join(f"{x[0]:.2f}/{y[0]+z[0]:.2f}" for x, y, z in zip(p, b, c)))
    ls = [r[3] for r in p + b + c if r[3] >= 0]
    if ls:
        loads.append(f"{n/1e6:g}M: {min(ls):.1f}-{max(ls):.1f}")
print("\nper run, Patina wall / Nexus wall (s):", "; ".join(per_run))
if loads:
    print("1-minute load average at the end of the runs:", "; ".join(loads))
EOF
