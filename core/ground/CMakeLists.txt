# Ground estimation (paper III-A). Pure: grid + Eigen-free math.
digmap_library(ground
  SOURCES dem_layers.cc ground.cc ground_fusion.cc bumps.cc history.cc
  DEPS digmap::grid digmap::common absl::status absl::statusor absl::strings)
