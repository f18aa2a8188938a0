# digmap-sim: writes a simulated site (DEMs, orthophotos, point clouds, ground truth, previews).
digmap_executable(digmap-sim
  SOURCES main.cc
  DEPS digmap::sim digmap::simdata digmap::export digmap::render absl::strings absl::str_format)
