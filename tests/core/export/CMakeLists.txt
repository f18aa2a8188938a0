# Imported targets are directory-scoped: GDAL is found in core/, so find it again here.
if(NOT TARGET GDAL::GDAL)
  find_package(GDAL CONFIG REQUIRED)
endif()
digmap_test(export_test
  SOURCES geotiff_writer_test.cc point_cloud_writer_test.cc
  DEPS digmap::export digmap::sim GDAL::GDAL)

# Interoperability with the ingest module: what export writes, io reads back unchanged.
if(TARGET digmap::io)
  digmap_test(export_io_test
    SOURCES export_io_test.cc
    DEPS digmap::export digmap::io digmap::sim)
endif()

# Cell polygons, GeoPackage / GeoJSON features and nav2 maps, on results of the real plan/fuse/reloc calls.
if(TARGET digmap::export_gis)
  digmap_test(export_gis_test
    SOURCES cell_polygons_test.cc feature_writer_test.cc nav2_map_test.cc
    DEPS digmap::export_gis digmap::plan digmap::fuse digmap::reloc GDAL::GDAL absl::strings)
  # The same exports opened by GDAL's command-line tools (gdal-bin); skipped without them.
  digmap_executable(export_samples
    SOURCES export_samples.cc
    DEPS digmap::export_gis digmap::export digmap::plan)
  add_test(NAME export_gdal_cli_test
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/gdal_cli_check.sh $<TARGET_FILE:export_samples>
            ${CMAKE_CURRENT_BINARY_DIR}/gdal_cli_samples)
  set_tests_properties(export_gdal_cli_test PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
