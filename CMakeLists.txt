# digmap: a map server for construction sites (semantic maps from daily drone DEMs).
cmake_minimum_required(VERSION 3.25)
# C is enabled on purpose: PCL's CMake config pulls VTK, whose MPI target needs C.
project(digmap VERSION 0.1.0 LANGUAGES C CXX)

option(DIGMAP_BUILD_TESTS "Build the tests" ON)
option(DIGMAP_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(DIGMAP_WERROR "Treat warnings as errors (CI sets this)" OFF)
option(DIGMAP_SANITIZER_TESTS
       "Also build the server libraries and their stress test with ASan and TSan (CI sets this)"
       OFF)
# libFuzzer targets (tests/fuzz; needs clang). A test build with gcc builds them in a clang
# sub-build instead when clang is present (DIGMAP_FUZZ_SMOKE, ctest fuzz_smoke).
option(DIGMAP_BUILD_FUZZERS "Build the libFuzzer targets (configure with clang++)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(DigmapHelpers)

find_package(absl REQUIRED)
find_package(Threads REQUIRED)
# Imported targets are directory-scoped: find everything here, once.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(spdlog REQUIRED)

if(DIGMAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()
if(DIGMAP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(server)
add_subdirectory(clients)
add_subdirectory(deploy)
if(DIGMAP_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
elseif(DIGMAP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
