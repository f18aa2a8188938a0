digmap_library(render
  SOURCES render.cc site_image.cc
  DEPS digmap::grid digmap::common digmap::objects opencv_core opencv_imgproc absl::status
       absl::statusor
  PRIVATE_DEPS opencv_imgcodecs)
