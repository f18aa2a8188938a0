#!/bin/bash
# Installs the Python client as a user does (clients/python/make_venv.sh: a fresh venv with
# system site packages, pip install offline) into VENV, then checks the installed package:
# it imports from another directory with the package read-only, its stubs and protos are
# inside it, and the source tree (never built) refuses with a hint instead of writing stubs.
# Usage: install_test.sh SOURCE_DIR VENV
set -eu
src=$1 venv=$2
fail() { echo "FAIL: $*" >&2; exit 1; }
bash "$src/clients/python/make_venv.sh" "$venv"
pkg=$("$venv/bin/python" -c "import digmap_client, os; print(os.path.dirname(digmap_client.__file__))")
[[ "$pkg" == "$venv"/lib/python3*/site-packages/digmap_client ]] || fail "imported from $pkg"
for f in v1/site_pb2.py v1/reloc_pb2_grpc.py grpc_health_v1/health_pb2_grpc.py \
  proto/digmap/v1/reloc.proto proto/grpc_health_v1/health.proto; do
  [[ -f "$pkg/$f" ]] || fail "missing $f in the installed package"
done
# Read-only: nothing may be written at import time (no stubs, no bytecode).
chmod -R a-w "$pkg"
trap 'chmod -R u+w "$pkg"' EXIT
ls_before=$(find "$pkg" | sort | md5sum)
(cd / && "$venv/bin/python" -c "
import digmap_client as d
assert d.class_name(d.object_class('dump_truck')) == 'dump_truck'
assert d.reloc_pb2.ObserveRequest(session_id='s').session_id == 's'
assert hasattr(d.reloc_pb2_grpc, 'RelocalizationServiceStub')
assert d.health_pb2.HealthCheckResponse.SERVING == 1
print('digmap_client', d.__version__, 'from', d.__file__)
") || fail "the read-only installed package does not import"
[[ "$(find "$pkg" | sort | md5sum)" == "$ls_before" ]] || fail "import wrote into the package"
# The source tree is not importable as a package and says how to install it.
out=$(cd "$src/clients/python" && /usr/bin/python3 -B -c "import digmap_client" 2>&1) &&
  fail "the source tree imported"
[[ "$out" == *"pip install"* ]] || fail "source-tree import error lacks the hint: $out"
[[ ! -e "$src/clients/python/digmap_client/v1" ]] || fail "stubs in the source tree"
echo "python_client_install_test: OK ($pkg)"
