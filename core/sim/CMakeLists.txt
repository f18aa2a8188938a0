# digmap::sim: the deterministic construction-site simulator (pure in-memory, no GDAL/OpenCV).
digmap_library(sim
  SOURCES site_simulator.cc layout.cc terrain.cc objects_classic.cc objects.cc solids.cc
          placement.cc family_day.cc sensor.cc shapes.cc outline.cc
  DEPS digmap::grid digmap::common digmap::objects absl::status absl::statusor
  PRIVATE_DEPS absl::strings absl::str_format absl::time Eigen3::Eigen)
