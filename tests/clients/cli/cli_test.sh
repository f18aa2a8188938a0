#!/bin/bash
# The digmap CLI against a real daemon: its conventions (help, exit codes, named errors),
# site, uploads with orthophotos (progress as plain lines and, under a pseudo-terminal, as a
# bar), detections, map, render, parking, surface labels and the site's surface model,
# relocalization (one step, a stream, unknown categories), the health probe, and garbage
# (non-zero exit status and the server's message).
# Usage: cli_test.sh DIGMAP DIGMAPD DIGMAP_SIM DEFAULT_MODEL
set -eu  # no pipefail: `grep -q` may close a pipe the CLI still writes to
cli_bin=$1 digmapd=$2 sim=$3 model=$4
tmp=$(mktemp -d /tmp/digmap_cli_test_XXXXXX)
source "$(dirname "$0")/../../lib/digmapd.sh"
trap 'stop_digmapd; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; [[ -f "$tmp/digmapd.log" ]] && tail -20 "$tmp/digmapd.log" >&2; exit 1; }

# CLI conventions that need no server: help exits 0 on stdout, usage errors exit 2 and name
# what is wrong.
expect_exit() {  # CODE WANT-IN-OUTPUT CLI-ARGS...  (stdout and stderr together)
  local code=$1 want=$2 out rc=0
  shift 2
  out=$("$cli_bin" "$@" 2>&1) || rc=$?
  [[ $rc == "$code" ]] || fail "'digmap $*' exited $rc, want $code: $out"
  [[ "$out" == *"$want"* ]] || fail "'digmap $*': want '$want' in: $out"
}
expect_exit 0 "observe-stream" --help
expect_exit 0 "usage: digmap upload --site ID --file FILE --time ISO [--format FMT]" help upload
expect_exit 0 "(required) capture time" upload --help
[[ "$("$cli_bin" help upload)" == "$("$cli_bin" upload --help)" ]] || fail "help upload != upload --help"
expect_exit 0 "site create" site --help
expect_exit 0 "usage: digmap site get ID" help site get
expect_exit 0 "ObserveStream call" observe-stream --help
expect_exit 2 "unknown command 'bogus'" bogus
expect_exit 2 "unknown command 'site bogus'" site bogus
expect_exit 2 "missing a subcommand after 'site'" site
expect_exit 2 "unknown command 'bogus'" help bogus
expect_exit 2 "site get: ID: 'abc' is not an integer" site get abc
expect_exit 2 "flights: --site: '1x' is not an integer" flights --site 1x
expect_exit 2 "park: --k: '2.5' is not an integer" park --site 1 --k 2.5
expect_exit 2 "site create: --origin: 'a' is not a number" site create --name n --origin a,2 --size-m 1,1
expect_exit 2 "upload: missing required flag --time ISO" upload --site 1 --file x.tif
expect_exit 2 "park: unknown flag --bogus" park --site 1 --bogus 3
expect_exit 2 "unexpected argument '2'" site get 1 2
if "$cli_bin" site get abc 2>&1 | grep -q stoll; then fail "'stoll' in an error"; fi

"$sim" --out "$tmp/sim" --preset default --days 2 --ortho >/dev/null
start_digmapd "$digmapd" "$tmp" --default-model-file "$model" || fail "digmapd did not start"
cli=("$cli_bin" --server "127.0.0.1:$digmapd_port")
for _ in $(seq 100); do "${cli[@]}" health >/dev/null 2>&1 && break; sleep 0.1; done
# The health probe: 0 when SERVING, 1 when nothing answers.
[[ "$("${cli[@]}" health)" == SERVING ]] || fail "health"
rc=0
"$cli_bin" --server 127.0.0.1:1 --timeout 2 health >/dev/null 2>&1 || rc=$?
[[ $rc == 1 ]] || fail "health without a server exited $rc, want 1"

# The site's geometry from the simulator's site.json.
read -r ox oy rows cols cs ex ey eyaw d0 d1 road_y < <(/usr/bin/python3 -c "
import json, sys
s = json.load(open(sys.argv[1])); g = s['grid']; e = s['entrance']
print(g['origin_x'], g['origin_y'], g['rows'], g['cols'], g['cell_size'], e['x'], e['y'],
      e['yaw'], s['dates'][0], s['dates'][1], s['roads'][0][0][1])" "$tmp/sim/site.json")
"${cli[@]}" site create --name cli --origin "$ox,$oy" --rows "$rows" --cols "$cols" --cell "$cs" \
  --entrance "$ex,$ey,$eyaw" | grep -q "site 1 'cli'" || fail "site create"
# Day 0 with stderr not a terminal: plain progress lines.
"${cli[@]}" upload --site 1 --file "$tmp/sim/day_00.tif" --time "$d0" \
  --ortho "$tmp/sim/day_00_ortho.tif" >"$tmp/up.out" 2>"$tmp/up.err" || fail "upload day 0"
grep -q "processed in" "$tmp/up.out" || fail "upload day 0: $(cat "$tmp/up.out")"
grep -Eq "^sent [0-9.]+ MiB in [0-9.]+ s \([0-9.]+ [KMG]?i?B/s\)$" "$tmp/up.err" &&
  grep -q "^processing 100% done$" "$tmp/up.err" || fail "plain progress lines: $(cat "$tmp/up.err")"
# Day 1 under a pseudo-terminal: the bar; every line's last frame reaches 100%.
printf -v cmd '%q ' "${cli[@]}" upload --site 1 --file "$tmp/sim/day_01.tif" --time "$d1" \
  --ortho "$tmp/sim/day_01_ortho.tif"
script -qfec "$cmd" /dev/null >"$tmp/tty.out" || fail "upload day 1: $(cat "$tmp/tty.out")"
/usr/bin/python3 - "$tmp/tty.out" <<'PY' || fail "progress bar: $(cat -v "$tmp/tty.out")"
import re, sys
data = open(sys.argv[1], "rb").read().decode()
# What a terminal shows: per line the last frame after a carriage return; every frame
# erases the rest of its line (ESC [ K), so no character of a longer frame survives.
frames = re.findall(r"\r([^\r\n]*)", data)
assert frames and all(f.endswith("\x1b[K") for f in frames if f), frames[:3]
shown = [re.split(r"\r", l.rstrip("\r"))[-1].replace("\x1b[K", "") for l in data.split("\n")]
bar = r"\[#{30}\] 100%"
assert any(re.fullmatch(r"sending    " + bar + r"  [0-9.]+ MiB of [0-9.]+ MiB  [0-9.]+ [KMG]?i?B/s  \d+ s total", l)
           for l in shown), shown
assert any(re.fullmatch(r"processing " + bar + r"  done", l) for l in shown), shown
assert any(l.startswith("processed in") for l in shown), shown
PY
n=$("${cli[@]}" detections --flight 1 | wc -l)
(( n > 20 )) || fail "only $n detections"
"${cli[@]}" --json map --site 1 | grep -q '"regions"' || fail "map --json"
"${cli[@]}" park --site 1 --vehicle dump_truck --k 1 | grep -q "score" || fail "park"
# render --json: what was written.
"${cli[@]}" --json render --site 1 --out "$tmp/map.png" --detections >"$tmp/render.json" || fail "render"
/usr/bin/python3 - "$tmp/render.json" "$tmp/map.png" <<'PY' || fail "render --json: $(cat "$tmp/render.json")"
import json, os, sys
r = json.load(open(sys.argv[1]))
assert r["path"] == sys.argv[2] and r["width"] > 0 and r["height"] > 0, r
assert r["png_bytes"] == os.path.getsize(sys.argv[2]) > 0, r
assert "detections of the latest flight" in r["drawn"], r
PY

# Exports into a folder: the files the server streams, opened with GDAL's own tools when
# gdal-bin is installed (CI installs it).
mkdir -p "$tmp/exports"
"${cli[@]}" export raster --site 1 --layer dem --cog --out "$tmp/exports" >"$tmp/export.out" ||
  fail "export raster: $(cat "$tmp/export.out")"
grep -q "^wrote $tmp/exports/site1_dem.tif (.*cloud-optimized)$" "$tmp/export.out" ||
  fail "export raster: $(cat "$tmp/export.out")"
"${cli[@]}" export raster --site 1 --layer field --class dump_truck --cells 0,0,100,200 \
  --name truck_field --out "$tmp/exports" >/dev/null || fail "export field"
"${cli[@]}" --json export vector --site 1 --out "$tmp/exports" >"$tmp/vector.json" || fail "export vector"
/usr/bin/python3 - "$tmp/vector.json" <<'PY' || fail "export vector --json: $(cat "$tmp/vector.json")"
import json, os, sys
files = json.load(open(sys.argv[1]))["files"]
assert len(files) == 1 and files[0]["path"].endswith("/site1_features.gpkg"), files
assert files[0]["bytes"] == os.path.getsize(files[0]["path"]) > 0, files
assert files[0]["media_type"] == "application/geopackage+sqlite3", files
PY
"${cli[@]}" export vector --site 1 --format geojson --layers regions --out "$tmp/exports" >/dev/null ||
  fail "export geojson"
"${cli[@]}" export nav2 --site 1 --layer keepout --out "$tmp/exports" >/dev/null || fail "export nav2"
for f in site1_keepout_mask.yaml site1_keepout_mask.pgm site1_keepout_mask_filter_info.yaml; do
  [[ -s "$tmp/exports/$f" ]] || fail "export nav2: no $f"
done
expect_exit 2 "--layer: unknown raster layer 'lava'" export raster --site 1 --layer lava
out=$("${cli[@]}" export raster --site 1 --layer dem --name ../x --out "$tmp/exports" 2>&1) &&
  fail "export with a bad name succeeded"
[[ "$out" == *INVALID_ARGUMENT* ]] || fail "export --name ../x: $out"
ls "$tmp/exports" | grep -q '\.part$' && fail "a .part file was left: $(ls "$tmp/exports")"
if command -v gdalinfo >/dev/null && command -v ogrinfo >/dev/null; then
  gdalinfo "$tmp/exports/site1_dem.tif" >"$tmp/gdalinfo.txt"
  for want in "LAYOUT=COG" 'ID["EPSG",6691]' "Size is $cols, $rows" "NoData Value=nan"; do
    grep -qF -- "$want" "$tmp/gdalinfo.txt" || fail "gdalinfo site1_dem.tif: no '$want'"
  done
  gdalinfo "$tmp/exports/truck_field.tif" | grep -qF "Size is 200, 100" || fail "gdalinfo truck_field.tif"
  ogrinfo -ro -so -al "$tmp/exports/site1_features.gpkg" >"$tmp/ogrinfo.txt"
  for want in "Layer name: detections" "Layer name: regions" "Layer name: parking_poses" \
      'ID["EPSG",6691]'; do
    grep -qF -- "$want" "$tmp/ogrinfo.txt" || fail "ogrinfo site1_features.gpkg: no '$want'"
  done
  ogrinfo -ro -so -al "$tmp/exports/site1_regions.geojson" | grep -qF 'ID["EPSG",4326]' ||
    fail "ogrinfo site1_regions.geojson"
fi

# An online backup on the server: a checked copy in the data dir's backups folder.
"${cli[@]}" backup >"$tmp/backup.out" || fail "backup: $(cat "$tmp/backup.out")"
grep -Eq "^backup digmap-[0-9]{8}T[0-9]{6}Z\.db: .*, 1 sites, 2 flights, quick_check ok" "$tmp/backup.out" ||
  fail "backup: $(cat "$tmp/backup.out")"
ls "$tmp"/data/backups/digmap-*.db >/dev/null || fail "no backup file in $tmp/data/backups"

# Relocalization on the simulator's landmark map: a step, an unknown category (rejected
# with the map's categories), and the drive over one ObserveStream.
/usr/bin/python3 -c "
import json, math, sys
lms = json.load(open(sys.argv[1]))['landmarks']
for a in lms:
    ds = [math.hypot(a['x'] - b['x'], a['y'] - b['y']) for b in lms]
    print(f\"{a['category']}, {a['x']!r}, {a['y']!r}: \" + ', '.join(f'{d:.3f}' for d in ds))
" "$tmp/sim/site.json" >"$tmp/landmarks.txt"
"${cli[@]}" sparse-map import --site 1 --file "$tmp/landmarks.txt" | grep -q "imported" || fail "sparse-map import"
session=$("${cli[@]}" reloc start --site 1 | sed -n 's/^session \([^ ]*\) over.*/\1/p')
[[ -n "$session" ]] || fail "reloc start"
category=$(sed -n '2p' "$tmp/landmarks.txt" | cut -d, -f1)
"${cli[@]}" reloc observe --session "$session" --left "$category:12.5" | grep -q "^step 1:" ||
  fail "reloc observe"
out=$("${cli[@]}" reloc observe --session "$session" --left lava:3 2>&1) && fail "unknown category accepted"
[[ "$out" == *"unknown landmark category 'lava'; the site's sparse map has: "*"$category"* ]] ||
  fail "unknown category: $out"
"${cli[@]}" reloc end --session "$session" | grep -q ended || fail "reloc end"
"${cli[@]}" observe-stream --site 1 --file "$tmp/sim/drive.csv" --until-converged >"$tmp/stream.out" ||
  fail "observe-stream: $(cat "$tmp/stream.out")"
grep -q "^step [0-9]*: .*converged" "$tmp/stream.out" || fail "observe-stream: $(cat "$tmp/stream.out")"
"${cli[@]}" --json observe-stream --site 1 --file - <"$tmp/sim/drive.csv" >"$tmp/stream.json" ||
  fail "observe-stream --json"
steps=$(/usr/bin/python3 -c "
import json, sys
lines = open(sys.argv[1]).read().splitlines()
assert all('candidates' in json.loads(l) or 'step' in json.loads(l) for l in lines)
print(len(lines))" "$tmp/stream.json") || fail "observe-stream --json lines: $(head -3 "$tmp/stream.json")"
(( steps == $(wc -l <"$tmp/sim/drive.csv") - 1 )) || fail "observe-stream: $steps steps"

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
# Model versions: the default exported, imported as the site's model (the stored flights
# re-classified in the background), listed, rolled back; a garbage model file refused.
default_id=$("${cli[@]}" model --site 1 | sed -n 's/^model \([0-9]*\) .*/\1/p')
[[ -n "$default_id" ]] || fail "model"
"${cli[@]}" model export --model "$default_id" --out "$tmp/model.dm" | grep -q "written to" ||
  fail "model export"
"${cli[@]}" model import --site 1 --file "$tmp/model.dm" | grep -q "^\* model" || fail "model import"
out=$("${cli[@]}" reclassification --site 1 --wait) || fail "reclassification: $out"
[[ "$out" == *" done, "*" flights in "* ]] || fail "reclassification: $out"
"${cli[@]}" model list --site 1 | grep -q "^  model $default_id " || fail "model list"
"${cli[@]}" model activate --site 1 --model "$default_id" | grep -q "^\* model $default_id " ||
  fail "model activate"
"${cli[@]}" reclassification --site 1 --wait >/dev/null || fail "reclassification after roll back"
head -c 1000 /dev/urandom >"$tmp/garbage.dm"
expect_error INVALID_ARGUMENT model import --site 1 --file "$tmp/garbage.dm"
expect_error NOT_FOUND model activate --site 1 --model 999
# Labelling: an area label around flight 1's first detection, what to label next, labels on
# both flights, then training and its report (held-out scores, warnings, confusion matrix).
read -r dcx dcy dlen < <("${cli[@]}" detections --flight 1 |
  sed -n '1s/.* at (\([-0-9.]*\), \([-0-9.]*\))  \([0-9.]*\) x .*/\1 \2 \3/p')
[[ -n "$dcx" ]] || fail "detections --flight 1: no detection to label"
box="$dcx,$dcy,$(/usr/bin/python3 -c "import sys; l = float(sys.argv[1]) + 1; print(f'{l},{l}')" "$dlen"),0"
out=$("${cli[@]}" label-area --flight 1 --class dump_truck --box "$box") || fail "label-area: $out"
[[ "$out" =~ ^"area label "[0-9]+" on flight 1: dump_truck, "[1-9][0-9]*" cells" ]] ||
  fail "label-area: '$out'"
expect_error INVALID_ARGUMENT label-area --flight 1 --class dump_truck "$ox,$oy;$((${ox%.*} + 5)),$((${oy%.*} + 5));$((${ox%.*} + 5)),$oy;$ox,$((${oy%.*} + 5))"
expect_error NOT_FOUND label-area --flight 99 --class noise --box "$box"
expect_exit 2 "give --flight or --site" label-next
out=$("${cli[@]}" label-next --flight 1 --limit 3) || fail "label-next: $out"
[[ "$out" =~ ^[0-9]+" unlabelled detections; the "[0-3]" most uncertain" ]] || fail "label-next: '$out'"
"${cli[@]}" label-next --site 1 | grep -q "unlabelled detections" || fail "label-next --site"
"${cli[@]}" label --flight 1 1=dump_truck | grep -q "labelled 1 detections" || fail "label 1"
"${cli[@]}" label --flight 2 1=noise >/dev/null || fail "label 2"
out=$("${cli[@]}" train --site 1) || fail "train: $out"
for want in "held out: none" " IoU  accuracy  support  labels" "confusion (rows: true" "dump_truck "; do
  [[ "$out" == *"$want"* ]] || fail "train report lacks '$want': $out"
done
"${cli[@]}" reclassification --site 1 --wait >/dev/null || fail "reclassification after training"
expect_error NOT_FOUND train --site 1 --with-sites 42
expect_exit 2 "--with-sites: 'x' is not an integer" train --site 1 --with-sites 2,x
# Nothing was lost: both flights and the site model are still there.
[[ $("${cli[@]}" flights --site 1 | wc -l) -ge 2 ]] || fail "flights lost"
"${cli[@]}" surface model --site 1 | grep -q "(site)" || fail "surface model lost"

# Access: --token / DIGMAP_TOKEN and --ca against a second daemon with TLS and a token (the
# first one's data dir stays as it is).
stop_digmapd
auth="$tmp/auth"
mkdir -p "$auth"
admin=$("$digmapd" token create --role admin --data-dir "$auth/data" 2>/dev/null) || fail "token create"
(cd "$auth" && openssl req -x509 -newkey rsa:2048 -nodes -keyout key.pem -out cert.pem -days 2 \
  -subj /CN=localhost -addext subjectAltName=DNS:localhost,IP:127.0.0.1 >/dev/null 2>&1) ||
  fail "openssl"
start_digmapd "$digmapd" "$auth" --default-model-file "$model" --tls-cert "$auth/cert.pem" \
  --tls-key "$auth/key.pem" || fail "digmapd with TLS did not start"
tls=("$cli_bin" --server "127.0.0.1:$digmapd_port" --ca "$auth/cert.pem" --timeout 10)
"${tls[@]}" health | grep -qx SERVING || fail "health over TLS without a token"
out=$("${tls[@]}" info 2>&1) && fail "info without a token succeeded: $out"
[[ "$out" == *UNAUTHENTICATED* && "$out" == *"Bearer"* ]] || fail "info without a token: $out"
"${tls[@]}" --token "$admin" info | grep -q "data dir" || fail "info with --token"
DIGMAP_TOKEN=$admin "${tls[@]}" site create --name tls --origin 0,0 --size-m 10,10 >/dev/null ||
  fail "site create with DIGMAP_TOKEN"
out=$("$cli_bin" --server "127.0.0.1:$digmapd_port" --token "$admin" --timeout 5 info 2>&1) &&
  fail "plaintext to the TLS port succeeded: $out"
[[ "$out" != *"$admin"* ]] || fail "an error message shows the token"
expect_exit 2 "--client-cert and --client-key need --ca" --client-cert x.pem --client-key k.pem health
stop_digmapd

echo "cli_test: OK ($cells road cells labelled per flight, $steps relocalization steps streamed)"
