digmap_library(common
  SOURCES object_class.cc surface_class.cc
  DEPS absl::status absl::statusor absl::strings)
