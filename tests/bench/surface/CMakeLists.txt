if(TARGET digmap::sim)
  digmap_benchmark(surface_bench SOURCES surface_bench.cc DEPS digmap::surface digmap::sim)
endif()
