digmap_test(server_config_test SOURCES config_test.cc DEPS digmap::server)
digmap_test(access_table_test SOURCES access_table_test.cc DEPS digmap::server)
digmap_test(costmap_cache_test SOURCES costmap_cache_test.cc DEPS digmap::server)
# Every generated proto file in the binary, referenced or not: the test walks the
# DescriptorPool for all digmap.v1 services, so a new .proto must not be left out by the
# linker (access_matrix_test does the same).
target_link_options(access_table_test PRIVATE "LINKER:--whole-archive"
                    "$<TARGET_FILE:digmap_proto>" "LINKER:--no-whole-archive")
digmap_test(site_service_test SOURCES site_service_test.cc DEPS digmap::server)
digmap_test(flight_service_test SOURCES flight_service_test.cc DEPS digmap::server)
digmap_test(site_state_test SOURCES site_state_test.cc DEPS digmap::server)
target_compile_definitions(site_state_test PRIVATE DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
add_dependencies(site_state_test default_model)
digmap_test(services_test SOURCES services_test.cc DEPS digmap::server)
target_compile_definitions(services_test PRIVATE DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}"
                           DIGMAP_DEFAULT_SURFACE_MODEL="${DIGMAP_DEFAULT_SURFACE_MODEL}")
add_dependencies(services_test default_model)
# The labelling loop of a new site through the in-process server: training re-classifies the
# stored flights, model versions, export / import (a few minutes on 2 busy cores).
digmap_test(model_lifecycle_test SOURCES model_lifecycle_test.cc TIMEOUT 900
            DEPS digmap::server digmap::sim digmap::export digmap::simdata gRPC::grpc++)
target_compile_definitions(model_lifecycle_test PRIVATE
                           DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}"
                           DIGMAP_DEFAULT_SURFACE_MODEL="${DIGMAP_DEFAULT_SURFACE_MODEL}")
add_dependencies(model_lifecycle_test default_model)
digmap_test(pipeline_processor_test SOURCES pipeline_processor_test.cc
            DEPS digmap::server digmap::sim digmap::export)
target_compile_definitions(pipeline_processor_test PRIVATE
                           DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}"
                           DIGMAP_DEFAULT_SURFACE_MODEL="${DIGMAP_DEFAULT_SURFACE_MODEL}")
add_dependencies(pipeline_processor_test default_model)

# The server under concurrent load for 30 s (stress_test.cc), plain and, with
# DIGMAP_SANITIZER_TESTS, on the ASan and TSan builds of the server libraries. Each runs
# about 31-60 s on 2 busy cores (TSan the slowest), so CI (scripts/test.sh) runs all three;
# the option is off by default only for the two extra builds of server/ it costs. The TSan
# run reads tsan.supp (third-party libraries only); LAUNCHER applies it to gtest discovery
# too, where static initializers of Debian's libraries already report.
function(digmap_stress_test name server_lib)
  cmake_parse_arguments(ARG "" "" "FLAGS;LAUNCHER" ${ARGN})
  digmap_test(${name} SOURCES stress_test.cc TIMEOUT 240 LAUNCHER ${ARG_LAUNCHER}
              DEPS ${server_lib} digmap::sim digmap::export gRPC::grpc++)
  target_compile_definitions(${name} PRIVATE DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}"
                             DIGMAP_DEFAULT_SURFACE_MODEL="${DIGMAP_DEFAULT_SURFACE_MODEL}")
  target_compile_options(${name} PRIVATE ${ARG_FLAGS})
  add_dependencies(${name} default_model)
endfunction()
digmap_stress_test(server_stress_test digmap::server)
if(DIGMAP_SANITIZER_TESTS)
  digmap_stress_test(server_stress_test_asan digmap::server_asan
                     FLAGS -fsanitize=address -fno-omit-frame-pointer
                     LAUNCHER env ASAN_OPTIONS=detect_leaks=1)
  digmap_stress_test(server_stress_test_tsan digmap::server_tsan FLAGS -fsanitize=thread
                     LAUNCHER env
                     TSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/tsan.supp:second_deadlock_stack=1)
endif()
digmap_test(store_test SOURCES store/sqlite_store_test.cc DEPS digmap::store ZLIB::ZLIB)
digmap_test(daemon_test SOURCES daemon_test.cc DEPS digmap::server digmap::sim digmap::export)
add_dependencies(daemon_test digmapd)
target_compile_definitions(daemon_test PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>")
find_package(GDAL CONFIG REQUIRED)
digmap_test(e2e_test SOURCES e2e_test.cc DEPS digmap::proto digmap::sim digmap::export digmap::reloc
            gRPC::grpc++ GDAL::GDAL)
add_dependencies(e2e_test digmapd default_model)
target_compile_definitions(e2e_test PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>"
                           DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}"
                           E2E_BASE_DIR="${CMAKE_CURRENT_BINARY_DIR}/e2e_base")
target_compile_definitions(daemon_test PRIVATE DIGMAP_DEFAULT_MODEL="${DIGMAP_DEFAULT_MODEL}")
add_dependencies(daemon_test default_model)

# Debian's python3-grpcio against the real daemon, stubs generated into a temp dir (the
# installed Python client is tested in tests/clients/python).
add_test(NAME python_health_test
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_health_test.py
          --digmapd $<TARGET_FILE:digmapd> --proto-root ${PROJECT_SOURCE_DIR}/proto
          --default-model ${DIGMAP_DEFAULT_MODEL})
set_tests_properties(python_health_test PROPERTIES TIMEOUT 120)

# The locking contracts of server/ checked by clang's thread-safety analysis (GCC, which
# builds everything, ignores the annotations).
find_program(DIGMAP_CLANGXX NAMES clang++-14 clang++)
if(DIGMAP_CLANGXX)
  add_test(NAME server_thread_safety
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/thread_safety_check.py
            --build-dir ${CMAKE_BINARY_DIR} --source-dir ${PROJECT_SOURCE_DIR}
            --clang ${DIGMAP_CLANGXX})
  set_tests_properties(server_thread_safety PROPERTIES TIMEOUT 600)
endif()

# Real-world inputs through the daemon: integer and scaled DEMs, point clouds and their CRS,
# RGBA orthophotos, refusals (GDAL writes the inputs).
digmap_test(inputs_e2e_test SOURCES inputs_e2e_test.cc
            DEPS digmap::proto digmap::sim digmap::export gRPC::grpc++ absl::strings GDAL::GDAL)
add_dependencies(inputs_e2e_test digmapd default_model)
target_compile_definitions(inputs_e2e_test PRIVATE DIGMAPD_PATH="$<TARGET_FILE:digmapd>")
