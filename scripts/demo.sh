#!/usr/bin/env bash
# The main job on an embedded default: builds digmap, simulates a construction site, starts
# digmapd on a fresh SQLite data dir, uploads the days, and asks for a dump-truck parking
# spot, the path to it with and without the semantic layer, and a relocalization; writes
# the semantic map as demo-out/semantic_map.png.
# Env: BUILD_DIR (default build), DAYS (default 6), PORT (default 50751), JOBS (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
build=${BUILD_DIR:-build}
days=${DAYS:-6}
port=${PORT:-50751}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" -j "${JOBS:-2}" --target digmapd digmap digmap-sim default_model python_client

out=demo-out
rm -rf "$out"
mkdir -p "$out"
echo "== Simulating a 200 m x 150 m construction site, $days daily flights (DEM + orthophoto)"
"$build/clients/sim/digmap-sim" --out "$out/sim" --preset default --days "$days" --ortho --preview | tail -n 1

echo "== Starting digmapd (data dir $out/data)"
"$build/server/digmapd" --listen "127.0.0.1:$port" --data-dir "$out/data" \
  --default-model-file "$build/default_model.dm" --log-level warn >"$out/digmapd.log" 2>&1 &
daemon=$!
trap 'kill $daemon 2>/dev/null || true; wait $daemon 2>/dev/null || true' EXIT
cli=("$build/clients/cli/digmap" --server "127.0.0.1:$port")
for _ in $(seq 100); do "${cli[@]}" health >/dev/null 2>&1 && break; sleep 0.1; done
"${cli[@]}" health

read -r origin size entrance < <(/usr/bin/python3 -c "
import json; s = json.load(open('$out/sim/site.json')); g = s['grid']; e = s['entrance']
print(f\"{g['origin_x']},{g['origin_y']} {g['cols'] * g['cell_size']},{g['rows'] * g['cell_size']} {e['x']},{e['y']},{e['yaw']}\")")
"${cli[@]}" site create --name demo-site --origin "$origin" --size-m "$size" --crs EPSG:6691 \
  --entrance "$entrance"

echo "== Uploading the flights"
for ((d = 0; d < days; d++)); do
  date=$(/usr/bin/python3 -c "import json; print(json.load(open('$out/sim/site.json'))['dates'][$d])")
  "${cli[@]}" upload --site 1 --file "$(printf '%s/sim/day_%02d.tif' "$out" "$d")" --time "$date" \
    --ortho "$(printf '%s/sim/day_%02d_ortho.tif' "$out" "$d")"
done

echo "== The fused semantic map (regions of the vehicle and material classes)"
"${cli[@]}" map --site 1 | grep -v " noise " | head -n 20

echo "== Queries"
# The Python client as installed into a venv by the python_client target (pip, offline).
"$build/clients/python/venv/bin/python" clients/python/examples/demo_queries.py --server "127.0.0.1:$port" --site 1 \
  --sim "$out/sim" --out "$out/semantic_map.png"

echo "== Done. Look at:"
echo "   $out/semantic_map.png          fused semantic map, best parking pose, both paths"
echo "   $out/sim/preview_day_00.png    the simulated day 0 with its ground truth"
echo "   $out/digmapd.log               the daemon's log"
