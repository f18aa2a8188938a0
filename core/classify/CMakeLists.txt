# Object features, bird's-eye images, the random forest and class-weight fitting.
digmap_library(classify
  SOURCES features.cc birdseye.cc forest.cc class_weights.cc
  DEPS digmap::objects digmap::grid digmap::common opencv_core absl::status absl::statusor
  PRIVATE_DEPS Eigen3::Eigen opencv_ml opencv_imgproc opencv_imgcodecs absl::strings)

# core/pipeline is not yet in DIGMAP_CORE_MODULES everywhere: add it from here when absent.
if(NOT TARGET digmap_pipeline AND EXISTS ${CMAKE_SOURCE_DIR}/core/pipeline/CMakeLists.txt)
  add_subdirectory(${CMAKE_SOURCE_DIR}/core/pipeline ${CMAKE_BINARY_DIR}/core/pipeline)
endif()
