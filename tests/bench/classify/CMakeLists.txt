digmap_benchmark(classify_bench
  SOURCES classify_bench.cc
  DEPS digmap::pipeline digmap::classify digmap::sim)
