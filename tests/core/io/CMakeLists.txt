# The tests write their own GeoTIFFs with GDAL (imported targets are directory-scoped).
find_package(GDAL CONFIG REQUIRED)
digmap_test(io_test
  SOURCES dem_reader_test.cc dem_security_test.cc dem_inputs_test.cc point_cloud_test.cc
          test_rasters.cc
  DEPS digmap::io digmap::export GDAL::GDAL)
