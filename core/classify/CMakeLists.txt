# Object features, bird's-eye images, the random forest and class-weight fitting.
digmap_library(classify
  SOURCES features.cc birdseye.cc forest.cc class_weights.cc calibration.cc
  DEPS digmap::objects digmap::grid digmap::common opencv_core absl::status absl::statusor
  PRIVATE_DEPS Eigen3::Eigen opencv_ml opencv_imgproc opencv_imgcodecs absl::strings)
