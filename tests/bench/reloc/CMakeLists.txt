digmap_benchmark(reloc_bench SOURCES reloc_bench.cc DEPS digmap::reloc)
