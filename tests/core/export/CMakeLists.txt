# Imported targets are directory-scoped: GDAL is found in core/, so find it again here.
if(NOT TARGET GDAL::GDAL)
  find_package(GDAL CONFIG REQUIRED)
endif()
digmap_test(export_test
  SOURCES geotiff_writer_test.cc point_cloud_writer_test.cc cell_polygons_test.cc
  DEPS digmap::export digmap::sim GDAL::GDAL)

# Interoperability with the ingest module: what export writes, io reads back unchanged.
if(TARGET digmap::io)
  digmap_test(export_io_test
    SOURCES export_io_test.cc
    DEPS digmap::export digmap::io digmap::sim)
endif()

# GeoPackage / GeoJSON features and nav2 maps, on results of the real plan/fuse/reloc calls.
if(TARGET digmap::export_gis)
  digmap_test(export_gis_test
    SOURCES feature_writer_test.cc nav2_map_test.cc
    DEPS digmap::export_gis digmap::plan digmap::fuse digmap::reloc GDAL::GDAL absl::strings)
endif()
