# Object clusters (paper III-B) and competing subclusters (III-C, Alg. 1). Pure: no GDAL,
# OpenCV or PCL.
digmap_library(segment
  SOURCES clusters.cc subclusters.cc groups.cc
  DEPS digmap::ground digmap::grid digmap::common absl::status absl::statusor
  PRIVATE_DEPS absl::strings)
