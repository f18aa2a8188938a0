digmap_benchmark(fuse_bench
  SOURCES fuse_bench.cc
  DEPS digmap::fuse)
