#!/bin/bash
# The digmap CLI against a real daemon: site, uploads with orthophotos, detections, map,
# parking, surface labels and the site's surface model, and garbage (non-zero exit status
# and the server's message). Usage: cli_test.sh DIGMAP DIGMAPD DIGMAP_SIM DEFAULT_MODEL
set -eu  # no pipefail: `grep -q` may close a pipe the CLI still writes to
cli_bin=$1 digmapd=$2 sim=$3 model=$4
tmp=$(mktemp -d /tmp/digmap_cli_test_XXXXXX)
daemon=
cleanup() {
  [[ -n "$daemon" ]] && kill "$daemon" 2>/dev/null && wait "$daemon" 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; [[ -f "$tmp/d.log" ]] && tail -20 "$tmp/d.log" >&2; exit 1; }

"$sim" --out "$tmp/sim" --preset default --days 2 --ortho >/dev/null
"$digmapd" --listen 127.0.0.1:0 --data-dir "$tmp/data" --port-file "$tmp/port" \
  --default-model-file "$model" >"$tmp/d.log" 2>&1 &
daemon=$!
for _ in $(seq 300); do [[ -s "$tmp/port" ]] && break; sleep 0.1; done
[[ -s "$tmp/port" ]] || fail "digmapd did not start"
cli=("$cli_bin" --server "127.0.0.1:$(cat "$tmp/port")")
for _ in $(seq 100); do "${cli[@]}" health >/dev/null 2>&1 && break; sleep 0.1; done

# The site's geometry from the simulator's site.json.
read -r ox oy rows cols cs ex ey eyaw d0 d1 road_y < <(/usr/bin/python3 -c "
import json, sys
s = json.load(open(sys.argv[1])); g = s['grid']; e = s['entrance']
print(g['origin_x'], g['origin_y'], g['rows'], g['cols'], g['cell_size'], e['x'], e['y'],
      e['yaw'], s['dates'][0], s['dates'][1], s['roads'][0][0][1])" "$tmp/sim/site.json")
"${cli[@]}" site create --name cli --origin "$ox,$oy" --rows "$rows" --cols "$cols" --cell "$cs" \
  --entrance "$ex,$ey,$eyaw" | grep -q "site 1 'cli'" || fail "site create"
for d in 0 1; do
  date=$([[ $d == 0 ]] && echo "$d0" || echo "$d1")
  "${cli[@]}" upload --site 1 --file "$tmp/sim/day_0$d.tif" --time "$date" \
    --ortho "$tmp/sim/day_0${d}_ortho.tif" | grep -q "processed in" || fail "upload day $d"
done
n=$("${cli[@]}" detections --flight 1 | wc -l)
(( n > 20 )) || fail "only $n detections"
"${cli[@]}" --json map --site 1 | grep -q '"regions"' || fail "map --json"
"${cli[@]}" park --site 1 --vehicle dump_truck --k 1 | grep -q "score" || fail "park"

# Surface labels: a 30 m x 2 m rectangle inside the first road, on cell edges: exactly
# (30 / cs) x (2 / cs) cells, on both flights; then the site's model.
read -r x0 x1 y0 y1 cells < <(/usr/bin/python3 -c "
import sys
ox, oy, cs, ry = map(float, sys.argv[1:])
snap = lambda v, o: o + round((v - o) / cs) * cs
x0, x1 = ox + 10, ox + 40
y0, y1 = snap(ry - 1, oy), snap(ry + 1, oy)
print(x0, x1, y0, y1, round((x1 - x0) / cs) * round((y1 - y0) / cs))" "$ox" "$oy" "$cs" "$road_y")
for f in 1 2; do
  out=$("${cli[@]}" surface label --flight "$f" "road=$x0,$y0;$x1,$y0;$x1,$y1;$x0,$y1")
  [[ "$out" == "labelled $cells cells" ]] || fail "surface label flight $f: '$out', want $cells cells"
done
"${cli[@]}" surface model --site 1 | grep -q "(default)" || fail "surface model before training"
"${cli[@]}" surface train --site 1 | grep -q "(site): site: $((2 * cells)) labelled cells of 2 flights" \
  || fail "surface train"
"${cli[@]}" surface model --site 1 | grep -q "(site)" || fail "surface model after training"

# Garbage: a non-zero exit status and the server's reason.
expect_error() {  # STATUS CLI-ARGS...
  local want=$1
  shift
  local out
  if out=$("${cli[@]}" "$@" 2>&1); then fail "'$*' succeeded: $out"; fi
  [[ "$out" == *"$want"* ]] || fail "'$*': want $want, got: $out"
}
expect_error INVALID_ARGUMENT surface label --flight 1 "lava=$x0,$y0;$x1,$y0;$x1,$y1"
expect_error INVALID_ARGUMENT surface label --flight 1 "road=1,2;3,4;5,6"
expect_error NOT_FOUND surface label --flight 99 "road=$x0,$y0;$x1,$y0;$x1,$y1"
expect_error NOT_FOUND surface train --site 42
head -c 1000 /dev/urandom >"$tmp/garbage.tif"
expect_error INVALID_ARGUMENT upload --site 1 --file "$tmp/garbage.tif" --time 2026-06-01
# Nothing was lost: both flights and the site model are still there.
[[ $("${cli[@]}" flights --site 1 | wc -l) -ge 2 ]] || fail "flights lost"
"${cli[@]}" surface model --site 1 | grep -q "(site)" || fail "surface model lost"
echo "cli_test: OK ($cells road cells labelled per flight)"
