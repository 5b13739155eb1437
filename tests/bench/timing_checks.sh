#!/bin/sh
# The wall-clock bounds that ctest does not assert (issue 11: "ctest asserts behaviour"): the
# same tests, run with PATINA_TIMING=1 so their timing assertions are on. Run on an idle machine.
#   ServerHttpTest.webSocketPushesJobProgress   each heartbeat reaches a subscriber within 1 s
#   e2e.web (web_viewer.test.js)                 igea's first frame within 10 s; no main-thread
#                                                decode-result/upload step or long-task share of 50 ms
# usage: tests/bench/timing_checks.sh BUILD_DIR
set -eu
build=${1:?usage: timing_checks.sh BUILD_DIR}
PATINA_TIMING=1 ctest --test-dir "$build" --output-on-failure \
  -R '^(ServerHttpTest\.webSocketPushesJobProgress|e2e\.web)$'
