digmap_test(server_config_test SOURCES config_test.cc DEPS digmap::server)
digmap_test(site_service_test SOURCES site_service_test.cc DEPS digmap::server)
digmap_test(flight_service_test SOURCES flight_service_test.cc DEPS digmap::server)
digmap_test(store_test SOURCES store/sqlite_store_test.cc DEPS digmap::store ZLIB::ZLIB)
digmap_test(daemon_test SOURCES daemon_test.cc DEPS digmap::server)
add_dependencies(daemon_test digmapd)
target_compile_definitions(daemon_test PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>")
digmap_test(e2e_test SOURCES e2e_test.cc DEPS digmap::proto digmap::sim digmap::export digmap::reloc
            gRPC::grpc++)
add_dependencies(e2e_test digmapd default_model)
target_compile_definitions(e2e_test PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>"
                           DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
target_compile_definitions(daemon_test PRIVATE DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
add_dependencies(daemon_test default_model)

# Debian's python3-grpcio against the real daemon, stubs generated into a temp dir (the
# installed Python client is tested in tests/clients/python).
add_test(NAME python_health_test
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_health_test.py
          --digmapd $<TARGET_FILE:digmapd> --proto-root ${PROJECT_SOURCE_DIR}/proto
          --default-model ${DIGMAP_DEFAULT_MODEL})
set_tests_properties(python_health_test PROPERTIES TIMEOUT 120)


# Real-world inputs through the daemon: integer and scaled DEMs, point clouds and their CRS,
# RGBA orthophotos, refusals (GDAL writes the inputs).
find_package(GDAL CONFIG REQUIRED)
digmap_test(inputs_e2e_test SOURCES inputs_e2e_test.cc
            DEPS digmap::proto digmap::sim digmap::export gRPC::grpc++ absl::strings GDAL::GDAL)
add_dependencies(inputs_e2e_test digmapd default_model)
target_compile_definitions(inputs_e2e_test PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>")
