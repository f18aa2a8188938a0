#!/bin/bash
# Runs each libFuzzer binary for SECONDS over a scratch copy of its seed corpus and prints
# one line per fuzzer (runs, coverage, corpus); fails on any crash, leak or input slower than
# 60 s (under ASan, PROJ alone takes seconds to set up a WGS84 -> JGD2011 warp on a busy machine).
# Usage: run_fuzzers.sh BIN_DIR CORPUS_DIR SECONDS NAME...
# A longer run: SECONDS=600 (README "Fuzzing"), or by hand: BIN_DIR/fuzz_pcd -max_total_time=600 DIR
set -uo pipefail
bin=$1 corpus=$2 seconds=$3
shift 3
# FUZZ_WORK=DIR keeps the grown corpora, logs and crashing inputs there.
if [[ -n "${FUZZ_WORK:-}" ]]; then
  work=$FUZZ_WORK
  mkdir -p "$work"
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
failed=0
for name in "$@"; do
  mkdir -p "$work/$name" "$work/$name.crashes"
  cp "$corpus/$name"/* "$work/$name/" 2>/dev/null || true
  # GDAL and PROJ keep process-wide caches until exit: leaks are checked per input only.
  ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 \
    "$bin/fuzz_$name" -max_total_time="$seconds" -timeout=60 -rss_limit_mb=2048 \
    -malloc_limit_mb=1024 -artifact_prefix="$work/$name.crashes/" -print_final_stats=1 \
    "$work/$name" >"$work/$name.log" 2>&1
  rc=$?
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$name.log" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$work/$name.log" | tail -1)
  files=$(ls "$work/$name" | wc -l)
  if ((rc != 0)); then
    failed=1
    echo "fuzz_$name: FAILED (exit $rc) after ${runs:-?} runs; the crashing input and log:" >&2
    ls "$work/$name.crashes" >&2
    tail -40 "$work/$name.log" >&2
  else
    echo "fuzz_$name: ${runs:-?} runs in ${seconds} s, ${cov:-cov: ?}, corpus $files files"
  fi
done
exit $failed
