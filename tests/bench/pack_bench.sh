#!/usr/bin/env bash
# Chunk throughput of nginx serving a patina-model/2 chunk pack as a static file vs patina-server
# answering the same requests (issue 13), in one run. nginx runs the deployed configuration
# (deploy/nginx/patina.conf: the pack from the blob root with sendfile, visibility asked of the
# server with auth_request and remembered 10 s) in front of the same server. wrk with 64
# keep-alive connections for DURATION seconds per load, each load one chunk read as a client
# reads it: `Range: bytes=offset-(offset+bytes-1)` of …/chunks.pack (the largest node of igea).
# Loads per round: patina-server pack Range, nginx pack Range (static), the same file from nginx
# without the visibility check (as a CDN serves a public model), patina-server node URL
# (…/nodes/N), the node URL through nginx (proxied). Needs wrk and nginx (Debian), a built
# patina-server and patina-bake. Not part of ctest.
#   tests/bench/pack_bench.sh [BUILD_DIR] [DURATION_S] [REPEATS]
# Environment: THREADS (server threads, nginx workers and wrk threads; default 2).
set -euo pipefail
# shellcheck source=tests/bench/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
bench_setup pack-bench "$@"
nginx_pid=""
cleanup() {
  [ -n "$nginx_pid" ] && kill "$nginx_pid" 2>/dev/null && wait "$nginx_pid" 2>/dev/null || true
  bench_stop_server
  rm -rf "$work"
}
trap cleanup EXIT
bench_need wrk nginx

# 1. igea published through the real API by one worker, as a patina-model/2 version.
data="$work/data"; mkdir -p "$data"
export PATINA_ADMIN_TOKEN="pack-bench-$$-$(date +%s)"
token="$PATINA_ADMIN_TOKEN"
bench_start_server "$data"
model="$(c -X POST -H "Authorization: Bearer $token" -H 'Content-Type: application/json' \
  -d '{"name":"igea","public":true,"scene":{"version":1,"kind":"object","effects":{}}}' "$api/api/models" |
  python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')"
job="$(c -X PUT -H "Authorization: Bearer $token" -H 'Content-Type: application/octet-stream' \
  --data-binary @"$root/../shared/data/igea.ply" "$api/api/models/$model/mesh?filename=igea.ply" |
  python3 -c 'import json,sys; print(json.load(sys.stdin)["job"])')"
bench_wait_job "$token" "$job"
base="/api/models/$model/versions/1"
c "$api$base/index.json" > "$work/index.json"
read -r format node_id offset bytes < <(python3 -c '
import json, sys
index = json.load(open(sys.argv[1]))
n = max(index["nodes"], key=lambda n: n["bytes"])
print(index.get("format", "?"), n["id"], n.get("offset", -1), n["bytes"])' "$work/index.json")
[ "$format" = "patina-model/2" ] || { echo "pack_bench: the version is $format, not patina-model/2" >&2; exit 1; }
range="bytes=$offset-$((offset + bytes - 1))"

# 2. nginx with the deployed configuration in front of that server.
nginx_port="$(bench_free_port)"
mkdir -p "$work/nginx/tmp"
PATINA_NGINX_PREFIX="$work/nginx" PATINA_NGINX_USER="$(id -un)" PATINA_LISTEN="127.0.0.1:$nginx_port" \
  PATINA_UPSTREAMS="server 127.0.0.1:$port;" PATINA_BLOB_ROOT="$data" PATINA_MAX_UPLOAD=1g BENCH_MODEL="$model" python3 - "$root" "$work" <<'EOF'
import os, re, sys
root, work = sys.argv[1], sys.argv[2]
out = []
for line in open(f"{root}/deploy/nginx/patina.conf"):
    if not line.lstrip().startswith("#"):
        line = re.sub(r"\$\{(PATINA_[A-Z_]+)\}", lambda m: os.environ[m.group(1)], line)
    out.append(line)
# the same worker count as the server's threads; no access log (as a loaded site would tune it)
conf = "".join(out).replace("worker_processes auto;", f"worker_processes {os.environ.get('THREADS', '2')};")
conf = re.sub(r"access_log [^;]*;", "access_log off;", conf, count=1)
# For comparison only: the same file without the visibility check (a public model on a CDN).
plain = (f"    location = /bench/chunks.pack {{ alias {os.environ['PATINA_BLOB_ROOT']}/models/"
         f"{os.environ['BENCH_MODEL']}/1/chunks.pack; }}\n\n    location = /nginx-health {{")
conf = conf.replace("    location = /nginx-health {", plain, 1)
open(f"{work}/nginx/nginx.conf", "w").write(conf)
EOF
nginx -p "$work/nginx" -c "$work/nginx/nginx.conf" -g 'daemon off;' 2>"$work/nginx.err" &
nginx_pid=$!
for _ in $(seq 100); do c "http://127.0.0.1:$nginx_port/nginx-health" >/dev/null 2>&1 && break; sleep 0.1; done

# The same bytes from both, and nginx answered from the file (its ETag is mtime-size, the
# server's a SHA-256).
c -H "Range: $range" "$api$base/chunks.pack" > "$work/from-server"
c -H "Range: $range" "http://127.0.0.1:$nginx_port$base/chunks.pack" > "$work/from-nginx"
c "$api$base/nodes/$node_id" > "$work/node"
cmp "$work/from-server" "$work/from-nginx" && cmp "$work/from-server" "$work/node" ||
  { echo "pack_bench: nginx and patina-server answer different bytes" >&2; exit 1; }
nginx_etag="$(curl -sI --noproxy '*' -H "Range: $range" "http://127.0.0.1:$nginx_port$base/chunks.pack" | tr -d '\r' | sed -n 's/^[Ee][Tt][Aa][Gg]: //p')"
case "$nginx_etag" in \"*-*\") ;; *) echo "pack_bench: nginx did not serve the pack itself (ETag $nginx_etag)" >&2; exit 1 ;; esac

run() {  # round name url [range]
  if [ -n "${4:-}" ]; then bench_wrk "$1" "$2" "$3" -H "Range: $4"; else bench_wrk "$1" "$2" "$3"; fi
}
echo "server: $server; node $node_id of igea, $bytes bytes at offset $offset of chunks.pack; wrk -t$threads -c64" \
  "-d${duration}s; $(nproc) cores; load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "| round | load | requests/s | transfer/s | p99 latency | errors |"
echo "|---|---|---:|---:|---:|---|"
for round in $(seq "$repeats"); do
  run "$round" "patina-server pack Range" "$api$base/chunks.pack" "$range"
  run "$round" "nginx pack Range (static)" "http://127.0.0.1:$nginx_port$base/chunks.pack" "$range"
  run "$round" "nginx pack Range (static, no visibility check)" "http://127.0.0.1:$nginx_port/bench/chunks.pack" "$range"
  run "$round" "patina-server node URL" "$api$base/nodes/$node_id"
  run "$round" "nginx node URL (proxied)" "http://127.0.0.1:$nginx_port$base/nodes/$node_id"
done
python3 - "$work" "$repeats" <<'EOF'
import statistics, sys
w, repeats = sys.argv[1], int(sys.argv[2])
r = lambda k, n: float(open(f"{w}/{k}-{n}.rps").read())
static, plain, proxied = [], [], []
for k in range(1, repeats + 1):
    static.append(r(k, "nginx pack Range (static)") / r(k, "patina-server pack Range"))
    plain.append(r(k, "nginx pack Range (static, no visibility check)") / r(k, "patina-server pack Range"))
    proxied.append(r(k, "nginx node URL (proxied)") / r(k, "patina-server node URL"))
    print(f"round {k}: nginx static pack {static[-1]:.2f}x patina-server, without the check {plain[-1]:.2f}x, "
          f"nginx proxied {proxied[-1]:.2f}x")
print(f"median of {repeats}: nginx static pack {statistics.median(static):.2f}x patina-server's pack Range "
      f"({statistics.median(plain):.2f}x without the visibility check), "
      f"nginx proxied {statistics.median(proxied):.2f}x patina-server's node URL")
EOF
