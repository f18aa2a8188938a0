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
