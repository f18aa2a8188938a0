# The tests write their own GeoTIFFs with GDAL (imported targets are directory-scoped).
find_package(GDAL CONFIG REQUIRED)
digmap_test(io_test
  SOURCES dem_reader_test.cc dem_security_test.cc dem_inputs_test.cc point_cloud_test.cc
          point_cloud_limits_test.cc
          test_rasters.cc
  DEPS digmap::io digmap::export GDAL::GDAL)
target_compile_definitions(io_test PRIVATE DIGMAP_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus")

# Our PCD / PLY readers against PCL's writer and reader: PCL only in this test binary.
find_package(PCL 1.13 QUIET COMPONENTS common io)
if(PCL_FOUND)
  digmap_test(io_pcl_compare_test
    SOURCES point_cloud_pcl_test.cc
    DEPS digmap::io ${PCL_LIBRARIES})
endif()
