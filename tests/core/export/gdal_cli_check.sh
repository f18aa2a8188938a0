#!/bin/sh
# Opens export_samples' files with GDAL's own command-line tools (gdal-bin): the COG layout,
# CRS and nodata of the rasters, the layers, counts and CRS of the vector files, the nav2
# PGM as a plain image. Exit 77 (ctest SKIP) when gdalinfo / ogrinfo are not installed.
set -eu
samples=$1
out=$2
command -v gdalinfo >/dev/null 2>&1 && command -v ogrinfo >/dev/null 2>&1 || {
  echo "gdalinfo/ogrinfo not on PATH (Debian package gdal-bin): skipped"
  exit 77
}
rm -rf "$out"
mkdir -p "$out"
"$samples" "$out"

expect() {  # expect FILE PATTERN...: every pattern occurs in FILE (fixed strings)
  file=$1
  shift
  for pattern in "$@"; do
    if ! grep -qF -- "$pattern" "$file"; then
      echo "FAIL: '$pattern' not in the output:"
      cat "$file"
      exit 1
    fi
  done
}

gdalinfo "$out/dem_cog.tif" >"$out/dem_cog.txt"
expect "$out/dem_cog.txt" "Driver: GTiff" "LAYOUT=COG" "COMPRESSION=DEFLATE" \
  'ID["EPSG",6691]' "Size is 240, 200" "Origin = (381000.000000000000000,3951050.000000000000000)" \
  "NoData Value=nan" "Description = elevation"
gdalinfo "$out/dem.tif" >"$out/dem.txt"
expect "$out/dem.txt" "Size is 240, 200" "NoData Value=nan"
gdalinfo "$out/sediment_window.tif" >"$out/window.txt"
expect "$out/window.txt" "Size is 120, 100" \
  "Origin = (381030.000000000000000,3951025.000000000000000)"

ogrinfo -ro -so -al "$out/features.gpkg" >"$out/features.txt"
expect "$out/features.txt" "using driver \`GPKG'" "Layer name: detections" \
  "Geometry: Multi Polygon" "Layer name: regions" "Layer name: parking_poses" \
  "Layer name: paths" "Geometry: Line String" "Layer name: map_nodes" "Layer name: road_nodes" \
  "Feature Count: 2" 'ID["EPSG",6691]' "confidence: Real" "class: String"
ogrinfo -ro -al "$out/regions.geojson" >"$out/regions.txt"
expect "$out/regions.txt" "using driver \`GeoJSON'" 'ID["EPSG",4326]' "MULTIPOLYGON"

gdalinfo "$out/map.pgm" >"$out/map.txt"
expect "$out/map.txt" "Size is 240, 200"
expect "$out/map.yaml" "image: \"map.pgm\"" "mode: trinary" "resolution: 0.250000" \
  "origin: [381000.000000, 3951000.000000, 0.0]"
expect "$out/speed_mask.yaml" "mode: scale" "occupied_thresh: 1.000000" "free_thresh: 0.000000"
echo "gdalinfo/ogrinfo: all exports open"
