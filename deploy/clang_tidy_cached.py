#!/usr/bin/env python3
"""clang-tidy over every project translation unit of a compile_commands.json, in parallel, with
a cache of clean results (used by deploy/lint.sh).

A translation unit is checked once per distinct (clang-tidy version, .clang-tidy, compile
command, preprocessed source with its comments and macro definitions): the preprocessed text
holds every header the unit reads, so an edit to any of them, a NOLINT comment included,
checks the unit again. The key ignores whitespace and the checkout's path, so a change of
layout only (clang-format) or the same tree in another folder (a CI clone) reuses the verdict.
The one thing that can slip through: a layout change that moves a NOLINT comment off the line
of its finding (run with --no-cache to check everything afresh).
Only clean results are cached; a unit with findings is checked on every run until it is clean.
Exit status: 0 when every unit is clean, 1 otherwise.
"""
import argparse
import concurrent.futures
import hashlib
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
def project_units(build_dir):
    """Every unit whose source is in the checkout and outside the build folder (third-party code
    is not in the tree), so a new component (blobstore/) is checked without a list to extend."""
    with open(os.path.join(build_dir, "compile_commands.json"), encoding="utf-8") as f:
        entries = json.load(f)
    units = {}
    for e in entries:
        path = os.path.normpath(os.path.join(e["directory"], e["file"]))
        rel = os.path.relpath(path, ROOT)
        in_build = os.path.commonpath([path, build_dir]) == build_dir
        if not rel.startswith(".." + os.sep) and not in_build and path not in units:
            units[path] = e  # the fuzz targets recompile ingest sources: the first command wins
    return units


def single_command_database(units, folder):
    """A compile_commands.json with one command per unit: `clang-tidy -p` checks a file once for
    every command that compiles it, and the fuzz targets recompile 20 ingest and server sources
    (30 extra commands, the heaviest units among them)."""
    with open(os.path.join(folder, "compile_commands.json"), "w", encoding="utf-8") as f:
        json.dump(list(units.values()), f)


def compiler_args(entry):
    args = entry["arguments"] if "arguments" in entry else shlex.split(entry["command"])
    if os.path.basename(args[0]) == "ccache":
        args = args[1:]
    out, skip = [], False
    for a in args:
        if skip:
            skip = False
            continue
        if a in ("-o", "-MF", "-MT", "-MQ"):
            skip = True
            continue
        if a in ("-c", "-MD", "-MMD"):
            continue
        out.append(a)
    return out


WHITESPACE = re.compile(rb"\s+")


def cache_key(path, entry, fingerprint):
    # -P: no line markers (their line numbers change with the layout); -C: comments (NOLINT);
    # -dD: macro definitions (checks read macros).
    pre = subprocess.run(compiler_args(entry) + ["-E", "-P", "-C", "-dD", "-o", "-"], cwd=entry["directory"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, check=False)
    if pre.returncode != 0:
        return None  # let clang-tidy report why it does not compile
    root = ROOT.encode()
    command = entry.get("command", " ".join(entry.get("arguments", []))).encode()
    h = hashlib.sha256(fingerprint)
    for part in (path.encode(), command, pre.stdout):
        h.update(WHITESPACE.sub(b"", part.replace(root, b"@ROOT@")) + b"\0")
    return h.hexdigest()


def check(path, entry, args, fingerprint):
    key = cache_key(path, entry, fingerprint)
    stamp = os.path.join(args.cache, key) if key else None
    if stamp and not args.no_cache and os.path.exists(stamp):
        return path, True, True, "", 0.0
    # Popen + wait4 rather than run(): the CPU seconds of this one clang-tidy process.
    proc = subprocess.Popen([args.clang_tidy, "-p", args.database, "--quiet", path], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    text = proc.stdout.read().decode(errors="replace")
    proc.stdout.close()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    cpu = usage.ru_utime + usage.ru_stime
    lines = [l for l in text.splitlines()
             if not l.endswith(" warnings generated.") and not l.endswith(" warning generated.")]
    clean = proc.returncode == 0 and not any(": warning: " in l or ": error: " in l for l in lines)
    if clean and stamp:
        os.makedirs(args.cache, exist_ok=True)
        with open(stamp, "w", encoding="utf-8") as f:
            f.write(os.path.relpath(path, ROOT) + "\n")
    return path, clean, False, "\n".join(lines), cpu


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--clang-tidy", default="clang-tidy-14")
    p.add_argument("--build-dir", default="build")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--cache", default=os.environ.get("PATINA_LINT_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "patina-lint"))
    p.add_argument("--no-cache", action="store_true", help="check every unit (still records clean ones)")
    p.add_argument("--slowest", type=int, default=0, metavar="N",
                   help="list the N checked units that took the most CPU time")
    p.add_argument("files", nargs="*", help="only these sources (default: every project unit)")
    args = p.parse_args()
    args.build_dir = os.path.abspath(args.build_dir)

    units = project_units(args.build_dir)
    if args.files:
        wanted = {os.path.abspath(f) for f in args.files}
        units = {k: v for k, v in units.items() if k in wanted}
    version = subprocess.run([args.clang_tidy, "--version"], stdout=subprocess.PIPE, check=True).stdout
    with open(os.path.join(ROOT, ".clang-tidy"), "rb") as f:
        fingerprint = version + b"\0" + f.read() + b"\0"

    start = time.monotonic()
    failed, cached, costs = [], 0, {}
    with tempfile.TemporaryDirectory(prefix="patina-tidy-") as database, \
            concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        args.database = database
        single_command_database(units, database)
        futures = [pool.submit(check, path, e, args, fingerprint) for path, e in sorted(units.items())]
        for fut in concurrent.futures.as_completed(futures):
            path, clean, from_cache, text, cpu = fut.result()
            cached += from_cache
            if not from_cache:
                costs[os.path.relpath(path, ROOT)] = cpu
            if not clean:
                failed.append(os.path.relpath(path, ROOT))
                print(text, flush=True)
    print(f"clang-tidy: {len(units)} translation units, {cached} clean in the cache, "
          f"{len(units) - cached} checked, {len(failed)} with findings "
          f"({time.monotonic() - start:.0f} s, {sum(costs.values()):.0f} s of clang-tidy CPU)")
    for rel, cpu in sorted(costs.items(), key=lambda kv: -kv[1])[:args.slowest]:
        print(f"clang-tidy: {cpu:6.1f} s CPU  {rel}")
    for f in sorted(failed):
        print(f"clang-tidy: findings in {f}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
