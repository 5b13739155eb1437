#!/bin/sh
# Re-bake benchmark (issue 7 "changing only ambientOcclusion.rays re-runs only that stage"):
# for igea and a generated 4M-triangle grid,
#   full    bake of scene A (AO 64 rays + SH order 1, 64 rays) into an empty cache,
#   rebake  of scene B (AO 128 rays, same SH) with that cache: only bakeAmbientOcclusion runs,
#   fresh   bake of scene B without a cache (what a re-bake cost before the cache),
# then seconds per stage side by side, peak RSS of each run ("r" = loaded from the cache), and the cache's files.
# usage: tests/bench/rebake_bench.sh BUILD_DIR [WORK_DIR] [SIZES]   (SIZES: "igea 4m" by default)
set -eu
build=${1:?usage: rebake_bench.sh BUILD_DIR [WORK_DIR] [SIZES]}
work=${2:-/tmp/patina-rebake-bench}
sizes=${3:-igea 4m}
bake="$build/bin/patina-bake"
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$work"
echo '{"version":1,"kind":"object","units":"mm","effects":{"ambientOcclusion":{"rays":64},"shOcclusion":{"order":1,"rays":64}}}' >"$work/a.json"
echo '{"version":1,"kind":"object","units":"mm","effects":{"ambientOcclusion":{"rays":128},"shOcclusion":{"order":1,"rays":64}}}' >"$work/b.json"
for size in $sizes; do
  case $size in
    igea) mesh="$here/../../../shared/data/igea.ply" ;;
    4m) mesh="$work/grid4m.ply"
        [ -f "$mesh" ] || "$bake" generate --kind grid --triangles 4000000 --seed 1 --out "$mesh" >/dev/null ;;
    *) echo "unknown size $size" >&2; exit 64 ;;
  esac
  rm -rf "$work/cache-$size"
  /usr/bin/time -f %M -o "$work/$size-full.rss" "$bake" bake --mesh "$mesh" --scene "$work/a.json" --out "$work/$size-a.sqlite" --cache "$work/cache-$size" --quiet >"$work/$size-full.json"
  /usr/bin/time -f %M -o "$work/$size-rebake.rss" "$bake" bake --mesh "$mesh" --scene "$work/b.json" --out "$work/$size-b.sqlite" --cache "$work/cache-$size" --quiet >"$work/$size-rebake.json"
  /usr/bin/time -f %M -o "$work/$size-fresh.rss" "$bake" bake --mesh "$mesh" --scene "$work/b.json" --out "$work/$size-fresh.sqlite" --quiet >"$work/$size-fresh.json"
  echo "### $size ($(jq '.stages[0].metrics.triangles' "$work/$size-full.json") triangles)"
  echo '| stage | full (A, empty cache) | rebake (B, cached) | fresh (B, no cache) |'
  echo '|---|---:|---:|---:|'
  jq -r -s '. as [$f, $r, $n] | ($f.stages | map(.name)) as $names
    | ($names[] as $s | [$s,
        ($f.stages[] | select(.name == $s) | .seconds),
        ($r.stages[] | select(.name == $s) | "\(.seconds * 1000 | round / 1000)\(if .reused then " r" else "" end)"),
        ($n.stages[] | select(.name == $s) | .seconds)]),
      ["**total**", ($f.stages | map(.seconds) | add), ($r.stages | map(.seconds) | add), ($n.stages | map(.seconds) | add)]
    | map(if type == "number" then (. * 1000 | round / 1000) else . end) | "| " + join(" | ") + " |"' \
    "$work/$size-full.json" "$work/$size-rebake.json" "$work/$size-fresh.json"
  # Same bytes as the fresh bake (every chunk): the determinism the cache relies on.
  if [ "$(sqlite3 "$work/$size-b.sqlite" 'SELECT group_concat(sha256) FROM (SELECT sha256 FROM nodes ORDER BY id)')" = \
       "$(sqlite3 "$work/$size-fresh.sqlite" 'SELECT group_concat(sha256) FROM (SELECT sha256 FROM nodes ORDER BY id)')" ]; then
    echo "rebake chunks == fresh chunks: yes"
  else
    echo "rebake chunks == fresh chunks: NO"
  fi
  echo "cache files:"
  ls -l "$work/cache-$size" | awk 'NR > 1 {printf "  %-22s %12d bytes\n", substr($9, 1, index($9, "-") - 1), $5}'
  echo "model file: $(stat -c %s "$work/$size-b.sqlite") bytes"
  echo "peak RSS (KiB): full $(tail -1 "$work/$size-full.rss"), rebake $(tail -1 "$work/$size-rebake.rss"), fresh $(tail -1 "$work/$size-fresh.rss")"
done
