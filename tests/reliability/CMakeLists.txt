# tests/reliability: the server tried as an outside client would (issue #15). Each test runs
# the real digmapd.
digmap_test(access_matrix_test SOURCES access_matrix_test.cc
            DEPS digmap::proto digmap::sim digmap::export gRPC::grpc++ absl::strings)
add_dependencies(access_matrix_test digmapd default_model)
# Every generated proto file linked in, so that the matrix's coverage test sees every
# digmap.v1 service in the DescriptorPool (see tests/server/CMakeLists.txt).
target_link_options(access_matrix_test PRIVATE "LINKER:--whole-archive"
                    "$<TARGET_FILE:digmap_proto>" "LINKER:--no-whole-archive")
target_compile_definitions(access_matrix_test PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>"
                           DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
# TLS and mTLS: certificates made at test time with the openssl command.
digmap_test(tls_test SOURCES tls_test.cc DEPS digmap::proto gRPC::grpc++ absl::strings)
add_dependencies(tls_test digmapd default_model)
target_compile_definitions(tls_test PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>"
                           DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
# Reliability tests against the real digmapd: one function for their common wiring (the
# generated protos linked whole, so that a coverage test sees every digmap.v1 service).
function(digmap_reliability_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  digmap_test(${name} SOURCES ${name}.cc TIMEOUT ${ARG_TIMEOUT}
              DEPS digmap::proto digmap::sim digmap::export gRPC::grpc++ absl::strings)
  add_dependencies(${name} digmapd default_model)
  target_link_options(${name} PRIVATE "LINKER:--whole-archive" "$<TARGET_FILE:digmap_proto>"
                      "LINKER:--no-whole-archive")
  target_compile_definitions(${name} PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>"
                             DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
endfunction()
# Bad input over every RPC: code, short message, nothing changed (about 10-20 s).
digmap_reliability_test(bad_input_test)
# SIGKILL at seeded random moments of two overlapping uploads, 12 rounds (about 30-60 s).
digmap_reliability_test(kill_during_upload_test TIMEOUT 240)
# The store's disk full (RLIMIT_FSIZE on the daemon): a clear refusal, nothing lost (about 10-20 s).
digmap_reliability_test(disk_full_test)
# The daemon under concurrent load (a bench tool: prints calls, errors, p50 / p99 / max per
# RPC). ctest runs 5 s of it and fails on any error, never on latency; README gives the
# numbers of a 30 s run with 8 clients.
digmap_executable(reliability_load_bench SOURCES reliability_load_bench.cc
                  DEPS digmap::proto digmap::sim digmap::export gRPC::grpc++ absl::strings
                       absl::str_format GTest::gtest Threads::Threads)
add_dependencies(reliability_load_bench digmapd default_model)
target_compile_definitions(reliability_load_bench PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>"
                           DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
add_test(NAME reliability_load_bench_short
         COMMAND reliability_load_bench --clients 4 --seconds 5 --flights 2 --size-m 60)
set_tests_properties(reliability_load_bench_short PROPERTIES TIMEOUT 120)
# max_rss_mb: above it the expensive calls are refused, the cheap ones answer (about 10 s).
digmap_reliability_test(memory_cap_test)
