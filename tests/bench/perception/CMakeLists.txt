# perception_bench: ns/cell of ground, height above ground, clusters, subcluster trees and
# the chain; PCL's APMF ground filter as the outside baseline (PCL only in pcl_baseline.cc).
if(DIGMAP_BUILD_BENCHMARKS)
  find_package(PCL 1.13 REQUIRED COMPONENTS common segmentation filters)
  digmap_benchmark(perception_bench
    SOURCES perception_bench.cc pcl_baseline.cc
    DEPS digmap::ground digmap::segment ${PCL_LIBRARIES})
endif()
