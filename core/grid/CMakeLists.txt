digmap_library(grid
  SOURCES site_grid.cc layer.cc raster.cc geometry.cc region.cc
  DEPS digmap::common absl::status absl::statusor absl::strings absl::function_ref)
