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
Verdicts are kept per unit (a clean batch vouches for each of its members), in the local cache
and, for CI's fresh clones, in the committed deploy/clang-tidy-verdicts.txt (written by
--record when the whole tree is clean): a clean clone checks only the units whose key is not
there, i.e. what changed since the last --record, so the test command can afford clang-tidy.

Batches: most of a unit's time is spent matching the checks against the AST of the headers it
includes (Boost.Beast, nlohmann/json, gtest), the same in every unit of a target. So units that
compile with the same command are checked together, up to --batch of them, as one generated
translation unit that #includes them (under BUILD/lint-batches/, so the checkout's .clang-tidy
applies): the headers are parsed and matched once per batch. The sources' own findings are
reported as before (HeaderFilterRegex covers the project's folders). A batch that does not
compile as one unit (two files define the same internal name) is split in halves until it
does, down to single units; `--batch 1` checks every unit alone.
bugprone-suspicious-include is off in a batch (the batch includes .cpp files by design);
deploy/lint.sh checks that rule over the tree with grep instead.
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


def cache_key(source, entry, fingerprint):
    # -P: no line markers (their line numbers change with the layout); -C: comments (NOLINT);
    # -dD: macro definitions (checks read macros).
    pre = subprocess.run(compiler_args(entry) + ["-E", "-P", "-C", "-dD", "-o", "-"], cwd=entry["directory"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, check=False)
    if pre.returncode != 0:
        return None  # let clang-tidy report why it does not compile
    root = ROOT.encode()
    command = " ".join(compiler_args(entry)[1:]).replace(entry["file"], "@UNIT@").encode()
    h = hashlib.sha256(fingerprint)
    for part in (source.encode(), command, pre.stdout):
        h.update(WHITESPACE.sub(b"", part.replace(root, b"@ROOT@")) + b"\0")
    return h.hexdigest()


def batch_entry(paths, entry, folder):
    """A compile command for one generated unit that #includes `paths` (compiled as `entry`
    compiles each of them), written under `folder` inside the checkout."""
    if len(paths) == 1:
        return paths[0], entry  # the unit's own command
    name = hashlib.sha256("\0".join(sorted(paths)).encode()).hexdigest()[:16] + ".cpp"
    unit = os.path.join(folder, name)
    text = "".join(f'#include "{p}"\n' for p in paths)
    if not os.path.exists(unit) or open(unit, encoding="utf-8").read() != text:
        with open(unit, "w", encoding="utf-8") as f:
            f.write(text)
    args = compiler_args(entry)
    source = os.path.normpath(os.path.join(entry["directory"], entry["file"]))
    args = [unit if os.path.normpath(os.path.join(entry["directory"], a)) == source else a for a in args]
    return unit, {"directory": entry["directory"], "file": unit, "arguments": args + ["-c"]}


DOES_NOT_COMPILE = "[clang-diagnostic-error]"


def run_tidy(unit, entry, args, batched):
    """clang-tidy on one unit with a compile database of that one command; (clean, output, cpu)."""
    with tempfile.TemporaryDirectory(prefix="patina-tidy-") as database:
        with open(os.path.join(database, "compile_commands.json"), "w", encoding="utf-8") as f:
            json.dump([entry], f)
        command = [args.clang_tidy, "-p", database, "--quiet"]
        if batched:
            command.append("--checks=-bugprone-suspicious-include")
        # Popen + wait4 rather than run(): the CPU seconds of this one clang-tidy process.
        proc = subprocess.Popen(command + [unit], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        text = proc.stdout.read().decode(errors="replace")
        proc.stdout.close()
        _, status, usage = os.wait4(proc.pid, 0)
    cpu = usage.ru_utime + usage.ru_stime
    lines = [l for l in text.splitlines()
             if not l.endswith(" warnings generated.") and not l.endswith(" warning generated.")]
    clean = os.waitstatus_to_exitcode(status) == 0 and not any(": warning: " in l or ": error: " in l for l in lines)
    return clean, lines, cpu


def check(paths, entry, args):
    """Checks the units `paths` (compiled alike) as one batch; returns a list of
    (paths, clean, output, cpu), more than one when the batch had to be split. A clean batch
    stamps each member's own key in the cache: its verdict holds for the unit alone."""
    if len(paths) == 1:
        entry = args.units[paths[0]]
    unit, unit_entry = batch_entry(paths, entry, args.batch_folder)
    clean, lines, cpu = run_tidy(unit, unit_entry, args, len(paths) > 1)
    if len(paths) > 1 and any(DOES_NOT_COMPILE in l for l in lines):
        # Not one program (e.g. two files' internal helpers share a name): check the halves.
        half = len(paths) // 2
        first = check(paths[:half], entry, args)
        return [(paths, True, "", cpu)] + first + check(paths[half:], entry, args)
    if clean:
        os.makedirs(args.cache, exist_ok=True)
        for p in paths:
            key = args.keys.get(p)
            if key:
                with open(os.path.join(args.cache, key), "w", encoding="utf-8") as f:
                    f.write(os.path.relpath(p, ROOT) + "\n")
    return [(paths, clean, "\n".join(lines), cpu)]


# A program's entry point: a unit that defines one (a benchmark, a fuzz target, a main.cpp) is
# checked alone, since two of them never compile as one unit.
ENTRY_POINT = re.compile(rb"^\s*(int\s+main\s*\(|BENCHMARK_MAIN\s*\(|extern\s+\"C\"\s+int\s+LLVMFuzzerTestOneInput)", re.M)


def batches(units, size):
    """Units grouped by their compile command (minus the file itself), each group cut into
    batches of at most `size` units, biggest first (the longest starts first)."""
    groups = {}
    for path, entry in sorted(units.items()):
        args = [a for a in compiler_args(entry) if os.path.normpath(os.path.join(entry["directory"], a)) != path]
        with open(path, "rb") as f:
            alone = ENTRY_POINT.search(f.read()) is not None
        groups.setdefault((entry["directory"], tuple(args), path if alone else ""), []).append(path)
    out = []
    for members in groups.values():
        count = -(-len(members) // size)  # as even as the batch size allows
        for i in range(count):
            part = members[i::count]
            out.append((part, units[part[0]]))
    return sorted(out, key=lambda b: -len(b[0]))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--clang-tidy", default="clang-tidy-14")
    p.add_argument("--build-dir", default="build")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--cache", default=os.environ.get("PATINA_LINT_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "patina-lint"))
    p.add_argument("--no-cache", action="store_true", help="check every unit (still records clean ones)")
    p.add_argument("--verdicts", default=os.path.join(ROOT, "deploy", "clang-tidy-verdicts.txt"),
                   help="committed keys of units found clean (default deploy/clang-tidy-verdicts.txt)")
    p.add_argument("--record", action="store_true",
                   help="when every unit is clean, rewrite --verdicts with the keys of this tree's units")
    p.add_argument("--batch", type=int, default=int(os.environ.get("PATINA_LINT_BATCH", "12")), metavar="N",
                   help="check up to N units with the same compile command as one (default 12; 1: each alone)")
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
    failed, costs = [], {}
    args.units = units
    args.batch_folder = os.path.join(args.build_dir, "lint-batches")
    os.makedirs(args.batch_folder, exist_ok=True)
    known = set()
    if not args.no_cache and os.path.exists(args.verdicts):
        with open(args.verdicts, encoding="utf-8") as f:
            known = {l.strip() for l in f if l.strip() and not l.startswith("#")}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        # Each unit's own key (its preprocessed text, flags, clang-tidy and .clang-tidy): a unit
        # whose key is in the committed verdicts or the local cache was found clean as it is.
        keys = dict(zip(units, pool.map(lambda u: cache_key(os.path.relpath(u, ROOT), units[u], fingerprint), units)))
        args.keys = keys
        def is_known(u):
            k = keys[u]
            return k is not None and not args.no_cache and (k in known or os.path.exists(os.path.join(args.cache, k)))
        todo = {u: e for u, e in units.items() if not is_known(u)}
        cached = len(units) - len(todo)
        work = batches(todo, max(1, args.batch))
        futures = [pool.submit(check, paths, e, args) for paths, e in work]
        for fut in concurrent.futures.as_completed(futures):
            for paths, clean, text, cpu in fut.result():
                label = os.path.relpath(paths[0], ROOT) + (f" (+{len(paths) - 1} in its batch)" if len(paths) > 1 else "")
                costs[label] = costs.get(label, 0.0) + cpu
                if not clean:
                    failed.append(label)
                    print(text, flush=True)
    print(f"clang-tidy: {len(units)} translation units, {cached} clean in the verdicts or the cache, "
          f"{len(todo)} checked in {len(work)} batches, {len(failed)} batches with findings "
          f"({time.monotonic() - start:.0f} s, {sum(costs.values()):.0f} s of clang-tidy CPU)")
    for rel, cpu in sorted(costs.items(), key=lambda kv: -kv[1])[:args.slowest]:
        print(f"clang-tidy: {cpu:6.1f} s CPU  {rel}")
    for f in sorted(failed):
        print(f"clang-tidy: findings in {f}")
    if args.record and not failed and not args.files:
        missing = [os.path.relpath(u, ROOT) for u, k in keys.items() if k is None]
        with open(args.verdicts, "w", encoding="utf-8") as f:
            f.write("# deploy/clang_tidy_cached.py --record: keys of the translation units found clean\n"
                    "# (clang-tidy version + .clang-tidy + compile command + preprocessed source). CI\n"
                    "# checks only the units whose key is not here. Refresh: deploy/lint.sh --record-tidy\n")
            f.write("".join(k + "\n" for k in sorted({k for k in keys.values() if k})))
        print(f"clang-tidy: recorded {len(set(keys.values()) - {None})} clean keys in {os.path.relpath(args.verdicts, ROOT)}"
              + (f" ({len(missing)} units without a key: {', '.join(missing)})" if missing else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
