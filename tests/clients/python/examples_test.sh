#!/bin/bash
# The Python client's examples (clients/python/examples), run by the installed package's
# python from a directory outside the checkout, against a real daemon on a simulated site.
# Usage: examples_test.sh SOURCE_DIR VENV DIGMAPD DIGMAP_SIM DEFAULT_MODEL
set -eu  # no pipefail: `grep -q` may close a pipe
src=$1 venv=$2 digmapd=$3 sim=$4 model=$5
tmp=$(mktemp -d /tmp/digmap_py_examples_XXXXXX)
source "$src/tests/lib/digmapd.sh"
trap 'stop_digmapd; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; [[ -f "$tmp/digmapd.log" ]] && tail -20 "$tmp/digmapd.log" >&2; exit 1; }

"$sim" --out "$tmp/sim" --preset default --days 2 >/dev/null
start_digmapd "$digmapd" "$tmp" --default-model-file "$model" || fail "digmapd did not start"
server="127.0.0.1:$digmapd_port"
# The site and its flights, created with the installed client.
mkdir "$tmp/elsewhere"
cd "$tmp/elsewhere"
"$venv/bin/python" - "$server" "$tmp/sim" <<'PY' || fail "site and uploads"
import json, os, sys
from digmap_client import Client
server, sim = sys.argv[1:]
s = json.load(open(os.path.join(sim, "site.json")))
g, e = s["grid"], s["entrance"]
with Client(server) as c:
    site = c.create_site("examples", origin=(g["origin_x"], g["origin_y"]),
                         size_m=(g["cols"] * g["cell_size"], g["rows"] * g["cell_size"]),
                         cell_size=g["cell_size"], crs=g["crs"],
                         entrance=(e["x"], e["y"], e["yaw"]))
    for day, date in enumerate(s["dates"]):
        c.upload(site.id, os.path.join(sim, f"day_{day:02d}.tif"), date)
    print(f"site {site.id}: {len(s['dates'])} flights")
PY
out=$("$venv/bin/python" "$src/clients/python/examples/park_and_path.py" --server "$server" \
  --site 1) || fail "park_and_path.py: $out"
echo "$out"
[[ "$out" == *"park at ("* && "$out" == *"semantic path"* ]] || fail "park_and_path.py output"
out=$("$venv/bin/python" "$src/clients/python/examples/demo_queries.py" --server "$server" \
  --site 1 --sim "$tmp/sim" --out "$tmp/elsewhere/map.png") || fail "demo_queries.py: $out"
echo "$out"
[[ "$out" == *"Parking suggestions"* && "$out" == *"Semantic map written"* ]] ||
  fail "demo_queries.py output"
"$venv/bin/python" -c "import sys; assert open(sys.argv[1], 'rb').read(8) == b'\\x89PNG\\r\\n\\x1a\\n'" \
  "$tmp/elsewhere/map.png" || fail "map.png is not a PNG"
echo "python_client_examples_test: OK"
