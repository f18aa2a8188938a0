digmap_library(fuse
  SOURCES edt.cc potential_field.cc fused_map.cc semantic_regions.cc
  DEPS digmap::grid digmap::objects digmap::common opencv_core opencv_imgproc absl::status
       absl::statusor absl::strings Threads::Threads)
