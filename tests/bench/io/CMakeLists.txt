# Point-cloud readers against PCL's loaders (PCL only in this benchmark).
find_package(PCL 1.13 QUIET COMPONENTS common io)
if(PCL_FOUND)
  digmap_benchmark(io_bench SOURCES io_bench.cc DEPS digmap::io ${PCL_LIBRARIES})
endif()
