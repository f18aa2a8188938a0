# digmap::export: writers for simulator and pipeline outputs (GeoTIFF via GDAL, PLY, LAS, JSON).
digmap_library(export
  SOURCES geotiff_writer.cc point_cloud_writer.cc
  DEPS digmap::grid digmap::common absl::status absl::statusor
  PRIVATE_DEPS GDAL::GDAL absl::strings absl::str_format)
