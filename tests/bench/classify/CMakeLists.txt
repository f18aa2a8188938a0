digmap_benchmark(classify_bench
  SOURCES classify_bench.cc
  DEPS digmap::pipeline digmap::simdata digmap::classify digmap::sim)
