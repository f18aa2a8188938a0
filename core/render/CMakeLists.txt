digmap_library(render
  SOURCES render.cc
  DEPS digmap::grid digmap::common opencv_core opencv_imgproc absl::status absl::statusor
  PRIVATE_DEPS opencv_imgcodecs)
