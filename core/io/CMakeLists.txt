# Ingest: GeoTIFF DEMs and orthophotos through GDAL (GTiff driver only), point clouds (PCD,
# PLY, LAS) by hand. GDAL stays private: the public headers show only digmap types.
digmap_library(io
  SOURCES crs.cc dem_reader.cc flight_input.cc gdal_util.cc las_reader.cc pcd_reader.cc
          ply_reader.cc point_cloud.cc point_cloud_formats.cc
  DEPS digmap::grid digmap::common absl::status absl::statusor absl::strings
  PRIVATE_DEPS GDAL::GDAL)
