#!/usr/bin/env bash
# The README's run command: installs what is missing, builds, bakes the sample scan
# (../shared/data/igea.ply) and serves it on localhost with one bake worker.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

deploy/install-deps.sh
CC=clang CXX=clang++ cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$(nproc)" --target patina-bake

sample="../shared/data/igea.ply"
[ -f "$sample" ] || { echo "run.sh: sample scan $sample is missing (see ../shared/data/README.md)" >&2; exit 66; }
build/bin/patina-bake ingest --mesh "$sample"
