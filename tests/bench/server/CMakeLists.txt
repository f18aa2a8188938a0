# digmap-bench-server: drives a running digmapd (started by the tool) and prints a table.
digmap_executable(digmap-bench-server
  SOURCES server_bench.cc
  DEPS digmap::proto digmap::sim digmap::export digmap::reloc gRPC::grpc++ Threads::Threads)
add_dependencies(digmap-bench-server digmapd default_model)
target_compile_definitions(digmap-bench-server PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>"
                           DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
