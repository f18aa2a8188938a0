# digmap::export: writers for simulator and pipeline outputs (GeoTIFF/COG via GDAL, PLY, LAS).
digmap_library(export
  SOURCES gdal_util.cc window.cc geotiff_writer.cc point_cloud_writer.cc cell_polygons.cc
  DEPS digmap::grid digmap::common absl::status absl::statusor absl::function_ref
  PRIVATE_DEPS GDAL::GDAL absl::strings absl::str_format)
