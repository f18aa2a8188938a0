#!/bin/sh
# Checks that digmap-sim's classic outputs (every family 0, layouts 0/1) are byte-identical
# to those recorded before the simulator grew families (tests/core/sim/data/classic_md5.txt).
# Usage: tests/core/sim/check_classic_md5.sh build/clients/sim/digmap-sim [WORKDIR]
# Takes ~1 min and ~270 MB in WORKDIR (default: a fresh temp dir, removed afterwards).
set -eu
SIM=$(realpath "$1")
REF=$(realpath "$(dirname "$0")/data/classic_md5.txt")
WORK=${2:-$(mktemp -d)}
mkdir -p "$WORK"
cd "$WORK"
"$SIM" --out tiny --preset tiny --ortho --pointcloud las --preview >/dev/null
"$SIM" --out def --preset default --ortho --pointcloud ply >/dev/null
"$SIM" --out def1 --preset default --layout 1 --one-band --seed 7 --days 3 >/dev/null
"$SIM" --out large --preset large --days 1 >/dev/null
# Only the files recorded (newer versions write more files, e.g. day_XX_ground.tif).
if md5sum --quiet -c "$REF"; then
  echo "classic outputs identical ($(wc -l < "$REF") files)"
  status=0
else
  echo "classic outputs DIFFER" >&2
  status=1
fi
[ -n "${2:-}" ] || rm -rf "$WORK"
exit $status
