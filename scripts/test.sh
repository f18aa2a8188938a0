#!/usr/bin/env bash
# Sets up, builds and runs every test (README's test command). Prints ctest's summary.
# Env: BUILD_DIR (default build), DIGMAP_WERROR (default OFF), JOBS (default 2),
# DIGMAP_SANITIZER_TESTS (default ON: the server libraries and their stress test are also
# built with ASan and TSan, and run).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
build_dir=${BUILD_DIR:-build}
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DDIGMAP_WERROR="${DIGMAP_WERROR:-OFF}" -DDIGMAP_BUILD_TESTS=ON -DDIGMAP_BUILD_BENCHMARKS=ON \
  -DDIGMAP_SANITIZER_TESTS="${DIGMAP_SANITIZER_TESTS:-ON}"
cmake --build "$build_dir" -j "${JOBS:-2}"
cd "$build_dir"
ctest --output-on-failure -j "${JOBS:-2}"
