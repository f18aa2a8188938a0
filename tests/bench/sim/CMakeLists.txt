digmap_benchmark(sim_bench
  SOURCES sim_bench.cc
  DEPS digmap::sim)
