# Ingest: GeoTIFF DEMs through GDAL, point clouds through PCL (PCD/PLY) and a LAS reader.
# GDAL and PCL stay private: the public headers show only digmap types, and only
# point_cloud_pcl.cc includes PCL headers (PCL's imported targets bring their include dirs).
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
digmap_library(io
  SOURCES crs.cc dem_reader.cc gdal_util.cc point_cloud.cc point_cloud_pcl.cc
  DEPS digmap::grid digmap::common absl::status absl::statusor absl::strings
  PRIVATE_DEPS GDAL::GDAL ${PCL_LIBRARIES})
