#!/bin/sh
# Ingest benchmark: generates 1M- and 10M-triangle grid meshes as binary PLY and OBJ, then
#  1. throughput of patina-bake's readers vs OpenMesh's in one process (ingest_bench),
#  2. peak RSS of `patina-bake ingest` per file (/usr/bin/time -v), next to the in-memory mesh.
# usage: tests/bench/ingest_bench.sh BUILD_DIR [WORK_DIR]   (numbers go to docs/benchmarks.md)
set -eu
build=${1:?usage: ingest_bench.sh BUILD_DIR [WORK_DIR]}
work=${2:-/tmp/patina-ingest-bench}
mkdir -p "$work"
bake="$build/bin/patina-bake"
for n in 1000000 10000000; do
  tag=$((n / 1000000))m
  [ -f "$work/grid$tag.ply" ] || "$bake" generate --kind grid --triangles $n --seed 1 --out "$work/grid$tag.ply" >/dev/null
  [ -f "$work/grid$tag.obj" ] || "$bake" generate --kind grid --triangles $n --seed 1 --out "$work/grid$tag.obj" >/dev/null
done
echo "## throughput (best of 3; OpenMesh on the 1M files)"
"$build/bench/ingest_bench" --repeat 3 --openmesh "$work/grid1m.ply" "$work/grid1m.obj"
"$build/bench/ingest_bench" --repeat 3 "$work/grid10m.ply" "$work/grid10m.obj"
echo "## peak memory of patina-bake ingest"
baseline=$(/usr/bin/time -f %M "$bake" --help 2>&1 >/dev/null | tail -1)
echo "baseline (patina-bake --help): $baseline KiB"
for f in grid1m.ply grid1m.obj grid10m.ply grid10m.obj; do
  out=$(/usr/bin/time -v "$bake" ingest --mesh "$work/$f" 2>"$work/time.txt")
  rss=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$work/time.txt")
  v=$(echo "$out" | sed -n 's/.*"vertices": \([0-9]*\).*/\1/p')
  t=$(echo "$out" | sed -n 's/.*"triangles": \([0-9]*\).*/\1/p')
  s=$(echo "$out" | sed -n 's/.*"seconds": \([0-9.]*\).*/\1/p')
  cpu=$(sed -n 's/.*User time (seconds): //p; s/.*System time (seconds): //p' "$work/time.txt" | paste -sd+ | bc)
  # In-memory mesh: 12 B position + 4 B colour per vertex (OBJ: no colour), 12 B per triangle.
  case $f in *.ply) per_vertex=16 ;; *) per_vertex=12 ;; esac
  mesh_kib=$(( (v * per_vertex + t * 12) / 1024 ))
  echo "$f: ingest seconds $s (process cpu $cpu s), peak RSS $rss KiB, mesh $mesh_kib KiB, ratio $(echo "scale=2; $rss / $mesh_kib" | bc), ratio over baseline $(echo "scale=2; ($rss - $baseline) / $mesh_kib" | bc)"
done
echo "## peak memory of OpenMesh's reader alone (TriMesh_ArrayKernelT, IO::read_mesh)"
om_base=$(/usr/bin/time -f %M "$build/bench/ingest_bench" 2>&1 >/dev/null | tail -1)
/usr/bin/time -f %M -o "$work/om.txt" "$build/bench/ingest_bench" --repeat 1 --openmesh-only "$work/grid10m.ply" >/dev/null
echo "grid10m.ply: OpenMesh peak RSS $(cat "$work/om.txt") KiB, baseline (ingest_bench, no files) $om_base KiB"
