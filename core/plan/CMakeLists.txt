digmap_library(plan
  SOURCES plan_failure.cc costmap.cc astar.cc smoothing.cc path_planner.cc parking.cc snap.cc
  DEPS digmap::fuse digmap::grid digmap::objects digmap::common absl::status absl::statusor
       absl::strings absl::cord
  PRIVATE_DEPS opencv_core opencv_imgproc)
