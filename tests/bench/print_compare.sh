#!/usr/bin/env bash
# Two patina-bake binaries print the same requests; their pixels must agree (issue 14: a change
# to the print loop that claims the same floats is checked here, docs/benchmarks.md "Technical
# prints"). For each request, at 1 and 2 threads: the TIFF and the preview compared by OIIO's
# `idiff -a` (pixels, so a change of compression or PNG level passes), the section SVGs by `cmp`.
# Not part of ctest. Prints one line per difference and a last line `N passed, N failed`.
#   tests/bench/print_compare.sh OLD_BAKE NEW_BAKE CAL_MODEL COLOUR_MODEL
# CAL_MODEL: a published version of the calibration solid with AO (`patina-bake generate --kind
# calibration`, baked as docs/benchmarks.md says); COLOUR_MODEL: one with colour and AO (e.g. the
# 1M relief baked with {"effects":{"color":{},"ambientOcclusion":{"rays":8}}}).
set -euo pipefail
[ $# -eq 4 ] || { echo "usage: $0 OLD_BAKE NEW_BAKE CAL_MODEL COLOUR_MODEL" >&2; exit 64; }
old="$1" new="$2" cal="$3" colour="$4"
command -v idiff >/dev/null || { echo "print_compare: needs idiff (openimageio-tools)" >&2; exit 1; }
work="$(mktemp -d /tmp/patina-print-compare.XXXXXX)"
trap 'rm -rf "$work"' EXIT

oblique='"view":{"direction":[0.3,-0.5,-0.8],"up":[0,1,0]}'
requests=(
  "$cal|{\"view\":\"front\",\"mmPerPixel\":0.05,\"style\":\"ao\"}"
  "$cal|{\"view\":\"front\",\"mmPerPixel\":0.05,\"style\":\"lambert\"}"
  "$cal|{\"view\":\"left\",\"mmPerPixel\":0.037,\"style\":\"lambert\"}"
  "$cal|{\"view\":\"top\",\"mmPerPixel\":0.041,\"style\":\"ao\"}"
  "$cal|{\"view\":\"back\",\"mmPerPixel\":0.03,\"style\":\"lambert\",\"scaleBar\":true}"
  "$cal|{$oblique,\"mmPerPixel\":0.04,\"style\":\"lambert\"}"
  "$cal|{$oblique,\"mmPerPixel\":0.04,\"style\":\"ao\"}"
  "$cal|{\"view\":\"front\",\"mmPerPixel\":0.1,\"style\":\"lambert\",\"samples\":4}"
  "$cal|{\"view\":\"front\",\"mmPerPixel\":0.1,\"style\":\"ao\",\"sections\":[{\"point\":[45,20,5],\"normal\":[0,0,1]}]}"
  "$cal|{\"view\":\"front\",\"mmPerPixel\":0.1,\"style\":\"normal\"}"
  "$cal|{\"view\":\"front\",\"mmPerPixel\":0.1,\"style\":\"depth\"}"
  "$colour|{\"view\":\"front\",\"mmPerPixel\":0.1,\"style\":\"lambert\"}"
  "$colour|{\"view\":\"front\",\"mmPerPixel\":0.07,\"style\":\"ao\"}"
  "$colour|{\"view\":{\"direction\":[0.2,0.3,-0.9],\"up\":[0,1,0]},\"mmPerPixel\":0.09,\"style\":\"lambert\"}"
  "$colour|{\"view\":\"front\",\"mmPerPixel\":0.2,\"style\":\"color+ao\"}"
  "$colour|{\"view\":\"front\",\"mmPerPixel\":0.11,\"style\":\"color\"}"
  "$colour|{\"view\":{\"direction\":[0.2,0.3,-0.9],\"up\":[0,1,0]},\"mmPerPixel\":0.09,\"style\":\"color\"}"
  "$colour|{\"view\":{\"direction\":[-0.4,0.1,-0.9],\"up\":[0,1,0]},\"mmPerPixel\":0.13,\"style\":\"color+ao\"}"
  "$colour|{\"view\":\"front\",\"mmPerPixel\":0.2,\"style\":\"color\",\"samples\":4}"
  "$colour|{\"view\":\"front\",\"mmPerPixel\":0.2,\"style\":\"color+ao\",\"sections\":[{\"point\":[0,0,4],\"normal\":[0,0.3,1]}]}"
)
passed=0 failed=0 n=0
for spec in "${requests[@]}"; do
  model="${spec%%|*}" request="${spec#*|}"
  for threads in 1 2; do
    n=$((n + 1))
    dir="$work/$n"
    mkdir -p "$dir"
    echo "$request" > "$dir/request.json"
    same=1
    for side in old new; do
      bake="$old"
      [ "$side" = new ] && bake="$new"
      if ! "$bake" print --model "$model" --request "$dir/request.json" --out "$dir/$side" --threads "$threads" \
        > "$dir/$side.log" 2>&1; then
        echo "print_compare: $side binary failed on $request ($threads threads): $(tail -1 "$dir/$side.log")"
        same=0
      fi
    done
    if [ "$same" = 1 ]; then
      idiff -q -a "$dir/old/print.tif" "$dir/new/print.tif" > /dev/null 2>&1 || same=0
      idiff -q -a "$dir/old/preview.png" "$dir/new/preview.png" > /dev/null 2>&1 || same=0
      for svg in "$dir"/old/*.svg; do
        [ -e "$svg" ] || continue
        cmp -s "$svg" "$dir/new/$(basename "$svg")" || same=0
      done
      [ "$same" = 1 ] || echo "print_compare: pixels differ: $request ($threads threads)"
    fi
    if [ "$same" = 1 ]; then passed=$((passed + 1)); else failed=$((failed + 1)); fi
    rm -rf "$dir"
  done
done
echo "$passed passed, $failed failed"
[ "$failed" = 0 ]
