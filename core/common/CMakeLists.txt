digmap_library(common
  SOURCES object_class.cc surface_class.cc input_format.cc
  DEPS absl::status absl::statusor absl::strings)
