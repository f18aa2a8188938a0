#!/usr/bin/env bash
# Installs the digmap Python client into a fresh venv the way a user does (pip, offline, on
# Debian's python3-grpcio/python3-protobuf), from a copy of this folder made self-contained
# (the protos copied in), so nothing is written into the checkout.
# Usage: clients/python/make_venv.sh VENV_DIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
venv=${1:?usage: make_venv.sh VENV_DIR}
stage=$(mktemp -d /tmp/digmap_client_src_XXXXXX)
trap 'rm -rf "$stage"' EXIT
tar -C "$here" --exclude=build --exclude='*.egg-info' --exclude=__pycache__ -cf - . |
  tar -C "$stage" -xf -
cp -r "$here/../../proto" "$stage/proto"
rm -rf "$venv"
/usr/bin/python3 -m venv --system-site-packages "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation --no-index \
  "$stage"
