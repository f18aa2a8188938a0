#!/bin/bash
# scripts/install-deps.sh --runtime, what the runtime image installs, names exactly the
# packages of the shared libraries the built binaries link (scripts/runtime-packages.py).
# Usage: runtime_packages_test.sh SOURCE_DIR BINARY...
set -euo pipefail
src=$1
shift
listed=$(bash "$src/scripts/install-deps.sh" --print-runtime | tr ' ' '\n' | sort)
linked=$(/usr/bin/python3 "$src/scripts/runtime-packages.py" needed "$@")
if [[ "$listed" != "$linked" ]]; then
  echo "FAIL: scripts/install-deps.sh runtime_pkgs differs from what the binaries link:" >&2
  diff <(echo "$listed") <(echo "$linked") >&2 || true
  exit 1
fi
echo "runtime_packages_test: OK ($(echo "$linked" | wc -l) packages)"
