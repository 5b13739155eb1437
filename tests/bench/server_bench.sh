#!/usr/bin/env bash
# patina-server vs nginx serving the same bytes (issue 4): wrk with 64 keep-alive connections for
# DURATION seconds against one chunk URL and against the index, and the same bytes as static
# files from nginx, all in one run. Needs wrk and nginx (Debian), a built patina-server and
# patina-bake. Not part of ctest.
#   tests/bench/server_bench.sh [BUILD_DIR] [DURATION_S] [REPEATS]
# REPEATS rounds of the four loads (default 3), each round's ratios printed, then the median
# ratio. Environment: THREADS (server threads, nginx workers and wrk threads; default 2),
# SERVER (a patina-server binary to measure instead of BUILD_DIR's, e.g. an older build),
# BAKE (the patina-bake its worker runs; default BUILD_DIR's), PERF_OUT (a file: perf record -g
# of the server during round 1's PERF_TARGET load, "index" (default) or "chunk").
set -euo pipefail
# shellcheck source=tests/bench/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
bench_setup server-bench "$@"
nginx_conf=""
cleanup() {
  bench_stop_server
  [ -n "$nginx_conf" ] && nginx -c "$nginx_conf" -s stop 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
bench_need wrk nginx

# 1. A published igea on a fresh data directory, through the real API and one worker.
data="$work/data"; mkdir -p "$data"
token="$("$server" token create --data "$data" --role staff --label bench)"
bench_start_server "$data"
c -X POST -H "Authorization: Bearer $token" -H 'Content-Type: application/json' \
  -d '{"name":"igea","scene":{"version":1,"kind":"object","effects":{}}}' "$api/api/models" > /dev/null
job="$(c -X PUT -H "Authorization: Bearer $token" -H 'Content-Type: application/octet-stream' \
  --data-binary @"$root/../shared/data/igea.ply" "$api/api/models/1/mesh?filename=igea.ply" | sed 's/.*"job":\([0-9]*\).*/\1/')"
bench_wait_job "$token" "$job"
index_url="/api/models/1/versions/1/index.json"
c "$api$index_url" > "$work/index.json"
# The largest chunk (the one a client waits longest for).
node="$(python3 -c 'import json,sys; n=max(json.load(open(sys.argv[1]))["nodes"], key=lambda n: n["bytes"]); print(n["id"], n["bytes"])' "$work/index.json")"
node_id="${node% *}"; node_bytes="${node#* }"
chunk_url="/api/models/1/versions/1/nodes/$node_id"
mkdir -p "$work/www"; chmod 755 "$work"
c "$api$chunk_url" > "$work/www/chunk.bin"
cp "$work/index.json" "$work/www/index.json"; chmod -R a+rX "$work/www"

# 2. nginx serving the same bytes as static files, same worker count.
nginx_port="$(bench_free_port)"
nginx_conf="$work/nginx.conf"
cat > "$nginx_conf" <<EOF
worker_processes $threads;
pid $work/nginx.pid;
error_log $work/nginx.err;
events { worker_connections 1024; }
http {
  access_log off;
  sendfile on;
  keepalive_requests 1000000;
  types { application/json json; application/octet-stream bin; }
  server { listen 127.0.0.1:$nginx_port; root $work/www; etag on; }
}
EOF
nginx -c "$nginx_conf"
sleep 0.3

run() {  # round name url
  local perf_pid=""
  if [ -n "${PERF_OUT:-}" ] && [ "$1" = 1 ] && [ "$2" = "patina-server ${PERF_TARGET:-index}" ]; then
    perf record -q -F 1999 -g -p "$server_pid" -o "$PERF_OUT" -- sleep "$duration" 2>/dev/null &
    perf_pid=$!
  fi
  bench_wrk "$1" "$2" "$3"
  [ -n "$perf_pid" ] && wait "$perf_pid"
  return 0
}
echo "server: $server; chunk: node $node_id, $node_bytes bytes; index: $(wc -c < "$work/index.json") bytes;" \
  "wrk -t$threads -c64 -d${duration}s; $(nproc) cores; load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "| round | target | requests/s | transfer/s | p99 latency | errors |"
echo "|---|---|---|---|---|---|"
for round in $(seq "$repeats"); do
  run "$round" "patina-server chunk" "$api$chunk_url"
  run "$round" "nginx chunk" "http://127.0.0.1:$nginx_port/chunk.bin"
  run "$round" "patina-server index" "$api$index_url"
  run "$round" "nginx index" "http://127.0.0.1:$nginx_port/index.json"
done
python3 - "$work" "$repeats" <<'EOF'
import statistics, sys
w, repeats = sys.argv[1], int(sys.argv[2])
r = lambda k, n: float(open(f"{w}/{k}-{n}.rps").read())
ratios = {"chunk": [], "index": []}
for k in range(1, repeats + 1):
    for t in ratios:
        ratios[t].append(r(k, f"patina-server {t}") / r(k, f"nginx {t}"))
    print(f"round {k}: chunk {ratios['chunk'][-1]:.2f}x nginx, index {ratios['index'][-1]:.2f}x nginx")
print(f"median of {repeats}: chunk {statistics.median(ratios['chunk']):.2f}x nginx, "
      f"index {statistics.median(ratios['index']):.2f}x nginx")
EOF
echo "server RSS after: $(awk '/VmRSS/ {print $2, $3}' /proc/$server_pid/status)"
