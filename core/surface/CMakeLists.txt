# Surface classes of orthophoto cells by colour and height (kNN colour+depth paper).
digmap_library(surface
  SOURCES colour_depth.cc scores.cc
  DEPS digmap::grid absl::status absl::statusor absl::flat_hash_map
  PRIVATE_DEPS opencv_core opencv_imgproc absl::strings)
