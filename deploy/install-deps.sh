#!/usr/bin/env bash
# Installs everything Patina's build, tests and demo need, from Debian's packages and the
# web client's committed npm lockfile. Idempotent: when everything is present it only checks
# (a few seconds) and installs nothing.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

packages=(
  build-essential cmake ninja-build pkg-config git curl ca-certificates
  clang libclang-rt-14-dev                       # fuzzers (libFuzzer) and sanitizers
  clang-format clang-tidy                        # deploy/lint.sh (ctest test `lint`)
  libboost1.81-dev                               # Asio + Beast (header-only)
  nlohmann-json3-dev
  libdraco-dev draco                             # Draco library and draco_encoder/decoder tools
  libopenmesh-dev
  libembree-dev
  libopenimageio-dev openimageio-tools
  libtiff-tools                                  # tiffinfo: print TIFFs read back by an outside tool (tests/unit/print)
  libmeshoptimizer-dev
  libtinygltf-dev                                # glTF 2.0 / GLB input (bake-worker/src/ingest)
  libzip-dev                                     # ZIP uploads of a scan made of several files
  blender                                        # headless importer/exporter: outside check of GLB input and export
  python3-numpy                                  # what blender's glTF importer needs (Debian does not pull it in)
  libsqlite3-dev sqlite3
  libpq-dev postgresql-15                        # PostgreSQL catalog (libpq) and the server its tests start
  libssl-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  chromium
  nginx                                          # tests/integration/multinode_test (load balancer + static packs)
  wrk                                            # tests/bench/server_bench.sh (not ctest)
  systemd python3-yaml                           # deploy/check_deploy.py (systemd-analyze verify, YAML)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed"; then
    missing+=("$p")
  fi
done

# Node.js 20 with npm: any install that provides both commands will do (Debian's nodejs+npm
# if none is present).
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then missing+=(nodejs npm); fi

if ((${#missing[@]})); then
  echo "install-deps: installing ${#missing[@]} Debian packages: ${missing[*]}"
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all ${#packages[@]} Debian packages present"
fi

# `npm ci` in a folder from its committed lockfile, skipped when its node_modules matches it.
npm_ci() {
  local dir="$here/$1"
  [ -f "$dir/package-lock.json" ] || return 0
  local stamp="$dir/node_modules/.patina-lock-sha256"
  local want
  want="$(sha256sum "$dir/package-lock.json" | cut -d' ' -f1)"
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "install-deps: npm ci in $1/"
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
    echo "$want" > "$stamp"
  else
    echo "install-deps: $1/node_modules matches package-lock.json"
  fi
}

# Web client packages; the outside OpenAPI tools of tests/contract/ (Redocly, Stoplight Prism).
npm_ci web-client
npm_ci tests/contract
# The outside readers of the exports (tests/export/: glTF-Validator, three.js, loaders.gl, CesiumJS).
npm_ci tests/export
