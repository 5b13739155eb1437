#!/usr/bin/env bash
# What the wrk benchmarks share (server_bench.sh, pack_bench.sh), sourced after `set -euo pipefail`:
#   bench_setup NAME [BUILD_DIR] [DURATION_S] [REPEATS]  sets root, build, duration (default 10),
#       repeats (default 3), threads ($THREADS, default 2), server and bake ($SERVER / $BAKE, default
#       BUILD_DIR's) and work (a fresh temp dir that the script's cleanup removes)
#   bench_need CMD...              exits naming the first command that is missing
#   c ARGS...                      curl, quiet, failing on HTTP errors, no proxy
#   bench_start_server DATA ARGS...  patina-server on a free loopback port with one worker; sets
#       server_pid, port and api (http://127.0.0.1:PORT)
#   bench_stop_server              stops it (for the script's cleanup)
#   bench_wait_job TOKEN JOB       waits for the job to be done; exits with its JSON if it failed
#   bench_free_port                prints a free loopback port
#   bench_wrk ROUND LOAD URL [WRK_ARGS...]  one wrk load: a Markdown row (requests/s, transfer/s,
#       p99 latency, errors) and its requests/s in $work/ROUND-LOAD.rps
bench_setup() {
  bench_name="$1"
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
  build="${2:-$root/build}"
  duration="${3:-10}"
  repeats="${4:-3}"
  threads="${THREADS:-2}"
  server="${SERVER:-$build/bin/patina-server}"
  bake="${BAKE:-$build/bin/patina-bake}"
  work="$(mktemp -d "/tmp/patina-$bench_name.XXXXXX")"
  server_pid=""
}

bench_need() {
  for cmd in "$@"; do
    command -v "$cmd" >/dev/null || { echo "$bench_name: needs $cmd (deploy/install-deps.sh)" >&2; exit 1; }
  done
}

c() { curl -sf --noproxy '*' "$@"; }

bench_start_server() {
  local data="$1"
  shift
  "$server" --data "$data" --port 0 --workers 1 --bake-binary "$bake" --threads "$threads" --web "$work/none" "$@" \
    > "$work/server.out" 2>"$work/server.err" &
  server_pid=$!
  for _ in $(seq 100); do grep -q listening "$work/server.out" 2>/dev/null && break; sleep 0.1; done
  port="$(sed -n 's/.*127.0.0.1:\([0-9]*\)\/.*/\1/p' "$work/server.out")"
  api="http://127.0.0.1:$port"
}

bench_stop_server() {
  [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null && wait "$server_pid" 2>/dev/null || true
}

bench_wait_job() {
  local token="$1" job="$2" state
  for _ in $(seq 1200); do
    state="$(c -H "Authorization: Bearer $token" "$api/api/jobs/$job" |
      python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')"
    [ "$state" = "done" ] && return 0
    if [ "$state" = failed ]; then
      echo "$bench_name: bake failed" >&2
      c -H "Authorization: Bearer $token" "$api/api/jobs/$job" >&2
      cat "$work/server.err" >&2
      exit 1
    fi
    sleep 0.2
  done
  echo "$bench_name: job $job did not finish" >&2
  exit 1
}

bench_free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

bench_wrk() {
  local round="$1" load="$2" url="$3"
  shift 3
  local out rps mbs p99 errors
  out="$(wrk -t"$threads" -c64 -d"${duration}s" --latency "$@" "$url")"
  rps="$(awk '/Requests\/sec/ {print $2}' <<<"$out")"
  mbs="$(awk '/Transfer\/sec/ {print $2}' <<<"$out")"
  p99="$(awk '$1=="99%" {print $2}' <<<"$out")"
  errors="$(grep -E 'Non-2xx|Socket errors' <<<"$out" | tr '\n' ' ' || true)"
  printf '| %s | %s | %s | %s | %s | %s |\n' "$round" "$load" "$rps" "$mbs" "$p99" "${errors:-none}"
  echo "$rps" > "$work/$round-$load.rps"
}
