# Sizes and write times of the exports on a simulated 500 x 500 m site (4M cells).
if(TARGET digmap::export_gis)
  digmap_benchmark(export_bench
    SOURCES export_bench.cc
    DEPS digmap::export_gis digmap::export digmap::fuse digmap::sim)
endif()
