# reclassify_bench: a site's stored flights re-classified after its model changed
# (SiteState's background job: layers read, features, forest, one transaction per flight,
# the site re-fused and published), 8 flights of 1M cells on a SQLite file.
digmap_benchmark(reclassify_bench
  SOURCES reclassify_bench.cc
  DEPS digmap::server digmap::sim digmap::export)
target_compile_definitions(reclassify_bench PRIVATE DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
add_dependencies(reclassify_bench default_model)
