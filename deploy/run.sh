#!/usr/bin/env bash
# The README's run command: installs what is missing, builds, starts patina-server with one
# bake worker on its embedded default (SQLite catalog in var/demo/), uploads and bakes the
# sample scan (../shared/data/igea.ply) the first time, and prints the URL to open.
#   PORT=8080 deploy/run.sh        (default port 8080; Ctrl-C stops the server)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

port="${PORT:-8080}"
data="var/demo"
sample="../shared/data/igea.ply"
# The sample has neither photos nor scan colours, so its scene asks for what it can show:
# ambient occlusion (the object preset's colour effect would mark every vertex "no data").
scene='{"version":1,"kind":"object","effects":{"ambientOcclusion":{"rays":128}}}'
[ -f "$sample" ] || { echo "run.sh: sample scan $sample is missing (see ../shared/data/README.md)" >&2; exit 66; }

deploy/install-deps.sh
CC=clang CXX=clang++ cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$(nproc)" --target patina-bake patina-server patina_web

mkdir -p "$data"
token_file="$data/admin-token"
[ -s "$token_file" ] || { head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n' > "$token_file"; chmod 600 "$token_file"; }
token="$(cat "$token_file")"
api="http://127.0.0.1:$port"

PATINA_ADMIN_TOKEN="$token" build/bin/patina-server --data "$data" --port "$port" --bind 127.0.0.1 \
  --workers 1 --web web-client/dist &
server_pid=$!
trap 'kill -TERM $server_pid 2>/dev/null; wait $server_pid 2>/dev/null' EXIT INT TERM

for _ in $(seq 1 100); do
  curl -fsS "$api/api/health" >/dev/null 2>&1 && break
  kill -0 "$server_pid" 2>/dev/null || { echo "run.sh: patina-server exited (port $port taken? set PORT=...)" >&2; exit 74; }
  sleep 0.1
done

auth=(-H "Authorization: Bearer $token")
field() { sed -n "s/.*\"$1\":\([0-9][0-9]*\).*/\1/p" | head -n 1; }

model="$(curl -fsS "${auth[@]}" "$api/api/models" | tr '{' '\n' | grep -F '"name":"Igea (sample)"' | field id || true)"
if [ -z "$model" ]; then
  echo "run.sh: creating the sample model and uploading $sample"
  model="$(curl -fsS "${auth[@]}" -H 'Content-Type: application/json' \
    -d "{\"name\":\"Igea (sample)\",\"scene\":$scene}" "$api/api/models" | field id)"
  job="$(curl -fsS "${auth[@]}" -T "$sample" "$api/api/models/$model/mesh?filename=igea.ply" | field job)"
  echo "run.sh: baking (job $job)"
  while :; do
    status="$(curl -fsS "${auth[@]}" "$api/api/jobs/$job")"
    state="$(echo "$status" | sed -n 's/.*"state":"\([a-z]*\)".*/\1/p')"
    stage="$(echo "$status" | sed -n 's/.*"stage":"\([A-Za-z]*\)".*/\1/p')"
    printf '\r  %-10s %-24s' "$state" "$stage"
    case "$state" in
      done) echo; break ;;
      failed|cancelled) echo; echo "run.sh: bake $state: $status" >&2; exit 70 ;;
    esac
    sleep 0.5
  done
fi

echo
echo "Patina is serving on $api"
echo "  open:   $api/view/$model      (model list: $api/ , upload page: $api/upload)"
echo "  staff token for the upload page: $(cat "$token_file")   (kept in $token_file)"
echo "Ctrl-C stops the server."
wait "$server_pid"
