#!/usr/bin/env bash
# Installs digmap's build and test dependencies from Debian 12 packages, idempotently:
# runs `apt-get update` once (only if something is missing) and installs exactly what is missing.
# Usage: scripts/install-deps.sh [--runtime | --print-runtime]   (--runtime: only what digmapd
# needs to run; --print-runtime: print that list and exit)
set -euo pipefail

build_pkgs=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libabsl-dev libpcl-dev libeigen3-dev libopencv-dev libopencv-contrib-dev
  libsqlite3-dev sqlite3 zlib1g-dev libdeflate-dev libssl-dev libspdlog-dev libfmt-dev libgdal-dev gdal-bin
  libcpp-httplib-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-14 libclang-rt-14-dev
  python3-grpcio python3-protobuf python3-numpy python3-skimage python3-pil python3-yaml
)
# clang-14 + libclang-rt-14-dev: the libFuzzer targets' clang sub-build (ctest fuzz_smoke).
# Exactly the packages of the shared libraries digmapd and digmap link (their NEEDED entries;
# the rest comes with these packages' dependencies). tests/deploy checks this list against the
# built binaries: scripts/runtime-packages.py needed build/server/digmapd build/clients/cli/digmap
runtime_pkgs=(
  libabsl20220623 libdeflate0 libfmt9 libgdal32 libgrpc++1.51 libgrpc29 libopencv-core406
  libopencv-imgcodecs406 libopencv-imgproc406 libopencv-ml406 libprotobuf32 libspdlog1.10
  libcpp-httplib0.11
  libsqlite3-0 libssl3
)

pkgs=("${build_pkgs[@]}")
case "${1:-}" in
  --runtime) pkgs=("${runtime_pkgs[@]}") ;;
  --print-runtime) echo "${runtime_pkgs[@]}"; exit 0 ;;  # for scripts/runtime-size.py
esac

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${#missing[@]} missing packages: ${missing[*]}"
SUDO=""
[[ $(id -u) -ne 0 ]] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
