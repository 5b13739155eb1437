#!/usr/bin/env bash
# Export time and size against the cut's geometric error (issue 16; docs/export.md): for igea
# (268,686 triangles, AO + SH order 1 baked, so the GLB carries _AO and _SH0.._SH3) and a generated
# 1M-triangle relief (geometry only), `patina-bake export` of the cut at every distinct node error,
# coarsest to finest, best of REPEATS runs, then the 3D Tiles tileset of each. Prints Markdown rows:
# | model | error (model units) | triangles | vertices | GLB bytes | bytes/triangle | decode s | encode s | total s |
# and | model | tiles | bytes | seconds |. Not part of ctest.
#   tests/bench/export_bench.sh [BUILD_DIR] [REPEATS]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
repeats="${2:-3}"
bake="${BAKE:-$build/bin/patina-bake}"
work="$(mktemp -d /tmp/patina-export-bench.XXXXXX)"
trap 'rm -rf "$work"' EXIT
command -v jq >/dev/null || { echo "export_bench: needs jq" >&2; exit 1; }

echo '{"version":1,"kind":"object","effects":{"ambientOcclusion":{"rays":16},"shOcclusion":{"order":1,"rays":16}}}' > "$work/igea.json"
echo '{"version":1,"kind":"object","effects":{}}' > "$work/relief.json"
"$bake" bake --mesh "$root/../shared/data/igea.ply" --scene "$work/igea.json" --out "$work/igea" --quiet > /dev/null
"$bake" generate --kind relief --triangles 1000000 --out "$work/relief.ply" > /dev/null
"$bake" bake --mesh "$work/relief.ply" --scene "$work/relief.json" --out "$work/relief" --quiet > /dev/null

echo "| model | error (model units) | triangles | vertices | GLB bytes | bytes/triangle | decode s | encode s | total s |"
echo "|---|---|---|---|---|---|---|---|---|"
for name in igea relief; do
  for error in $(jq -r '[.nodes[].error] | unique | reverse | .[]' "$work/$name/index.json"); do
    best=""
    for _ in $(seq "$repeats"); do
      out="$("$bake" export --model "$work/$name" --error "$error" --out "$work/cut.glb")"
      seconds="$(jq -r .seconds <<<"$out")"
      if [ -z "$best" ] || awk "BEGIN{exit !($seconds < $(jq -r .seconds <<<"$best"))}"; then best="$out"; fi
    done
    jq -r --arg m "$name" '"| \($m) | \(.requestedError) | \(.triangles) | \(.vertices) | \(.bytes) | \(.bytes / .triangles * 10 | round / 10) | \(.decodeSeconds * 1000 | round / 1000) | \(.encodeSeconds * 1000 | round / 1000) | \(.seconds * 1000 | round / 1000) |"' <<<"$best"
  done
done
echo
echo "| model | tiles | bytes | seconds |"
echo "|---|---|---|---|"
for name in igea relief; do
  rm -rf "$work/tiles"
  out="$("$bake" export --model "$work/$name" --tiles --out "$work/tiles")"
  jq -r --arg m "$name" '"| \($m) | \(.tiles) | \(.bytes) | \(.seconds * 1000 | round / 1000) |"' <<<"$out"
done
