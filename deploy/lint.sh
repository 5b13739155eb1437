#!/usr/bin/env bash
# The house style, checked: clang-format (.clang-format), clang-tidy (.clang-tidy) over every
# project source in a build's compile_commands.json, eslint (web-client/eslint.config.js) over
# web-client/src, tests/web, tests/e2e, tests/integration/*.js and tests/contract. Exits non-zero
# on any finding. ctest runs the clang-format and eslint passes as the tests lint.clang-format and
# lint.eslint (tests/CMakeLists.txt), so deploy/test.sh fails when they fail; the clang-tidy pass
# is the test lint.clang-tidy only in a build configured with -DPATINA_CLANG_TIDY_TEST=ON (a cold
# run costs ~1,000 s of CPU, 8 min of CI's 2 cores: see docs/style.md).
#   deploy/lint.sh                     checks with build/compile_commands.json
#   deploy/lint.sh --build-dir DIR     ... with DIR/compile_commands.json
#   deploy/lint.sh --fix-format        rewrites the C++ files in place instead of checking them
#   deploy/lint.sh --only clang-format|clang-tidy|eslint   one of the three
#   deploy/lint.sh --record-tidy       when clang-tidy is clean, rewrite deploy/clang-tidy-verdicts.txt
# clang-tidy takes 1-26 s of CPU per translation unit (it matches its checks against the whole
# AST, Boost.Beast's and nlohmann/json's included), so units compiled alike are checked in
# batches of up to $PATINA_LINT_BATCH (default 12) as one unit that includes them, which parses
# and matches those headers once per batch; each unit once even where the fuzz targets compile
# it again; a clean result is remembered per preprocessed batch + flags + config in
# $PATINA_LINT_CACHE (default ~/.cache/patina-lint): a rerun checks only what changed.
# PATINA_LINT_JOBS (default 2) clang-tidy processes run at once.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

build_dir=build
fix_format=0
only=""
record=()
while (($#)); do
  case "$1" in
    --build-dir) build_dir="$2"; shift 2 ;;
    --fix-format) fix_format=1; shift ;;
    --only) only="$2"; shift 2 ;;
    --record-tidy) record=(--record); shift ;;
    *) echo "lint.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
jobs="${PATINA_LINT_JOBS:-2}"

tool() {  # the versioned binary Debian 12 ships, or the unversioned one
  if command -v "$1-14" >/dev/null; then echo "$1-14"; elif command -v "$1" >/dev/null; then echo "$1";
  else echo "lint.sh: $1 is not installed (deploy/install-deps.sh installs it)" >&2; exit 2; fi
}
clang_format="$(tool clang-format)"
clang_tidy="$(tool clang-tidy)"

failed=()
start=$SECONDS
wanted() { [ -z "$only" ] || [ "$only" = "$1" ]; }

# 1. clang-format over every tracked C++ file.
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t cxx < <(git ls-files -- '*.cpp' '*.h' '*.hpp' '*.cc')
else  # an exported tree: the project's folders
  mapfile -t cxx < <(find protocol catalog blobstore bake-worker server tests \( -name '*.cpp' -o -name '*.h' \) | sort)
fi
if ! wanted clang-format; then
  :
elif ((fix_format)); then
  printf '%s\0' "${cxx[@]}" | xargs -0 -n 16 -P "$jobs" "$clang_format" -i
  echo "lint: clang-format rewrote ${#cxx[@]} files in place"
elif printf '%s\0' "${cxx[@]}" | xargs -0 -n 16 -P "$jobs" "$clang_format" --dry-run -Werror; then
  echo "lint: clang-format: ${#cxx[@]} files clean ($((SECONDS - start)) s)"
else
  failed+=(clang-format)
  echo "lint: clang-format: files above differ from .clang-format (deploy/lint.sh --fix-format rewrites them)"
fi

# 2. clang-tidy over the build's translation units (deploy/clang_tidy_cached.py).
t=$SECONDS
if ! wanted clang-tidy; then
  :
elif [ ! -f "$build_dir/compile_commands.json" ]; then
  echo "lint: $build_dir/compile_commands.json is missing (configure with cmake first)" >&2
  failed+=(clang-tidy)
elif included="$(git grep -nE '^\s*#\s*include\s*[<"][^">]*\.(c|cc|cpp|cxx)[">]' -- '*.cpp' '*.h' 2>/dev/null)"; then
  # bugprone-suspicious-include, which clang_tidy_cached.py turns off in its batches (they
  # include .cpp files by design): no source of the tree includes an implementation file.
  echo "$included"
  echo "lint: clang-tidy: the lines above include an implementation file (bugprone-suspicious-include)"
  failed+=(clang-tidy)
elif python3 deploy/clang_tidy_cached.py --clang-tidy "$clang_tidy" --build-dir "$build_dir" --jobs "$jobs" --slowest 5 "${record[@]}"; then
  echo "lint: clang-tidy clean ($((SECONDS - t)) s)"
else
  failed+=(clang-tidy)
fi

# 3. eslint over the web client and the JavaScript tests.
t=$SECONDS
eslint=web-client/node_modules/.bin/eslint
if ! wanted eslint; then
  :
elif [ ! -x "$eslint" ]; then
  echo "lint: $eslint is missing (deploy/install-deps.sh runs npm ci in web-client/)" >&2
  failed+=(eslint)
elif "$eslint" --max-warnings 0 -c web-client/eslint.config.js web-client/src web-client/*.js tests/web tests/e2e tests/integration/*.js tests/contract tests/export/*.js; then
  echo "lint: eslint clean ($((SECONDS - t)) s)"
else
  failed+=(eslint)
fi

if ((${#failed[@]})); then
  echo "lint: FAILED: ${failed[*]} ($((SECONDS - start)) s)"
  exit 1
fi
echo "lint: all clean ($((SECONDS - start)) s)"
