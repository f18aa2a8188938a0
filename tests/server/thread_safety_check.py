#!/usr/bin/python3
"""Checks the locking contracts of server/: the translation units of digmapd's libraries
(digmap_server, digmap_store) that lock, guard or require a lock are compiled with clang's
thread-safety analysis as errors (-fsyntax-only -Wthread-safety -Werror=thread-safety), with
the flags the build uses (compile_commands.json). GCC ignores ABSL_GUARDED_BY and friends;
this makes them checked. (A unit that only calls the public API of a locking class cannot
break its contracts: ABSL_LOCKS_EXCLUDED is not checked at call sites.)

Usage: thread_safety_check.py --build-dir BUILD --source-dir SRC [--clang clang++-14]
Exit status 0 when every unit passes; prints the analysis' errors otherwise."""
import argparse
import concurrent.futures
import json
import os
import re
import shlex
import subprocess
import sys

CHECKED_TARGETS = ("/digmap_server.dir/", "/digmap_store.dir/")
# A unit is checked when its source names one of these.
LOCKING = re.compile(r"MutexLock|Await\(|ABSL_GUARDED_BY|LOCKS_REQUIRED|LOCK_FUNCTION")
# Flags of the unit's command that take a value and only matter for its output.
DROPPED_WITH_VALUE = {"-o", "-MT", "-MF", "-MQ"}
DROPPED = {"-c", "-MD", "-MMD"}


def clang_command(entry, clang):
    args = shlex.split(entry["command"]) if "command" in entry else list(entry["arguments"])
    # Drop the launcher (ccache) and the compiler.
    while args and not args[0].startswith("-") and not args[1].startswith("-"):
        args.pop(0)
    args.pop(0)
    out = [clang]
    skip = False
    for a in args:
        if skip:
            skip = False
            continue
        if a in DROPPED_WITH_VALUE:
            skip = True
            continue
        if a in DROPPED or a == entry["file"] or a.startswith("-W"):
            continue  # the build's warnings are GCC's; only the analysis is checked here
        out.append(a)
    return out + ["-fsyntax-only", "-Wthread-safety", "-Wthread-safety-beta",
                  "-Werror=thread-safety", "-Werror=thread-safety-beta", entry["file"]]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--build-dir", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--clang", default="clang++-14")
    args = parser.parse_args()
    with open(os.path.join(args.build_dir, "compile_commands.json")) as f:
        entries = [e for e in json.load(f)
                   if any(t in e.get("output", e.get("command", "")) for t in CHECKED_TARGETS)]
    if not entries:
        print("no server translation units in compile_commands.json", file=sys.stderr)
        return 1
    def locks(entry):
        with open(entry["file"]) as src:
            return LOCKING.search(src.read()) is not None
    skipped = [e for e in entries if not locks(e)]
    entries = [e for e in entries if locks(e)]

    def check(entry):
        cmd = clang_command(entry, args.clang)
        run = subprocess.run(cmd, cwd=entry["directory"], capture_output=True, text=True)
        return entry["file"], run.returncode, run.stderr

    failed = 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        for path, rc, err in pool.map(check, entries):
            name = os.path.relpath(path, args.source_dir)
            if rc != 0:
                failed += 1
                print(f"FAIL {name}\n{err}")
            else:
                print(f"ok   {name}")
    print(f"{len(entries) - failed} of {len(entries)} locking server units pass -Wthread-safety "
          f"({len(skipped)} units without locks not compiled)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
