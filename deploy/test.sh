#!/usr/bin/env bash
# The README's test command: installs what is missing, builds every component and runs every
# test (C++ unit/integration/hard-case tests, bounded fuzz runs, Node tests of the web client's
# core and the Chromium end-to-end tests) through one ctest run, which includes the tests
# lint.clang-format, lint.eslint and lint.clang-tidy (deploy/lint.sh), so a style finding fails it.
#   deploy/test.sh              RelWithDebInfo build in build/
#   deploy/test.sh --sanitize   the same suite built with ASan+UBSan in build-asan/
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

build=build
extra=()
if [ "${1:-}" = "--sanitize" ]; then
  build=build-asan
  extra=(-DPATINA_SANITIZE=ON)
fi

deploy/install-deps.sh
jobs="$(nproc)"
CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${extra[@]}" >/dev/null
cmake --build "$build" -j"$jobs"
ctest --test-dir "$build" --output-on-failure -j"$jobs" --timeout 900
