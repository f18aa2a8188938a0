digmap_test(grid_test
  SOURCES site_grid_test.cc layer_test.cc raster_test.cc region_test.cc geometry_test.cc
  DEPS digmap::grid)
