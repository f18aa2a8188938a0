# libFuzzer targets for the readers of untrusted bytes (core/io) and the sparse map file.
#
# DIGMAP_BUILD_FUZZERS=ON (with clang): the fuzzers themselves; the libraries they reach are
# compiled with -fsanitize=fuzzer-no-link,address for coverage feedback.
# Otherwise, in a test build where clang++ and its libFuzzer runtime are present: a clang
# sub-build of only the fuzzers (build/fuzz) and the ctest entry fuzz_smoke, a short run of
# each over its seed corpus (tests/fuzz/corpus/<name>/). The sub-build compiles only core/io,
# grid, common and the map file's sources, without -Werror (clang's warnings are not gcc's).
set(DIGMAP_FUZZERS geotiff orthophoto pcd ply las map_file)

if(DIGMAP_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "DIGMAP_BUILD_FUZZERS needs clang (-DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  set(instrument -fsanitize=fuzzer-no-link,address -fno-omit-frame-pointer)
  foreach(lib digmap_io digmap_grid digmap_common)
    target_compile_options(${lib} PRIVATE ${instrument})
  endforeach()
  add_custom_target(fuzzers)
  foreach(name ${DIGMAP_FUZZERS})
    set(sources fuzz_${name}.cc)
    set(deps digmap::io)
    if(name STREQUAL "map_file")
      # The map file's two sources only (the rest of core/reloc needs a newer clang).
      list(APPEND sources ${PROJECT_SOURCE_DIR}/core/reloc/map_file.cc
           ${PROJECT_SOURCE_DIR}/core/reloc/semantic_map.cc)
      set(deps digmap::grid absl::status absl::statusor absl::strings)
    endif()
    digmap_executable(fuzz_${name} SOURCES ${sources} DEPS ${deps})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address -fno-omit-frame-pointer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address)
    add_dependencies(fuzzers fuzz_${name})
  endforeach()
  return()
endif()

option(DIGMAP_FUZZ_SMOKE "Build the fuzzers with clang and run each briefly in ctest" ON)
if(NOT DIGMAP_FUZZ_SMOKE)
  return()
endif()
find_program(DIGMAP_CLANGXX NAMES clang++-14 clang++)
find_program(DIGMAP_CLANG NAMES clang-14 clang)
if(NOT DIGMAP_CLANGXX OR NOT DIGMAP_CLANG)
  message(STATUS "fuzz_smoke: no clang found; the fuzzers are not built")
  return()
endif()
execute_process(COMMAND ${DIGMAP_CLANGXX} -print-file-name=libclang_rt.fuzzer-x86_64.a
                OUTPUT_VARIABLE fuzz_rt OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT fuzz_rt OR NOT EXISTS "${fuzz_rt}")
  # clang's resource directory (Debian: libclang-rt-14-dev).
  execute_process(COMMAND ${DIGMAP_CLANGXX} -print-resource-dir
                  OUTPUT_VARIABLE res OUTPUT_STRIP_TRAILING_WHITESPACE)
  file(GLOB fuzz_rt "${res}/lib/linux/libclang_rt.fuzzer-x86_64.a")
endif()
if(NOT fuzz_rt)
  message(STATUS "fuzz_smoke: clang has no libFuzzer runtime (libclang-rt-14-dev); skipped")
  return()
endif()
include(ExternalProject)
set(fuzz_dir ${CMAKE_BINARY_DIR}/fuzz)
set(launcher)
if(CMAKE_CXX_COMPILER_LAUNCHER)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
               -DCMAKE_C_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER})
endif()
ExternalProject_Add(digmap_fuzzers
  SOURCE_DIR ${PROJECT_SOURCE_DIR}
  BINARY_DIR ${fuzz_dir}
  CMAKE_ARGS -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=${DIGMAP_CLANGXX}
             -DCMAKE_C_COMPILER=${DIGMAP_CLANG} -DDIGMAP_BUILD_FUZZERS=ON
             -DDIGMAP_BUILD_TESTS=OFF -DDIGMAP_BUILD_BENCHMARKS=OFF -DDIGMAP_WERROR=OFF
             ${launcher}
  BUILD_COMMAND ${CMAKE_COMMAND} --build ${fuzz_dir} --target fuzzers
  INSTALL_COMMAND ""
  BUILD_ALWAYS ON
  USES_TERMINAL_BUILD ON)
add_test(NAME fuzz_smoke
  COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzers.sh ${fuzz_dir}/tests/fuzz
          ${CMAKE_CURRENT_SOURCE_DIR}/corpus 4 ${DIGMAP_FUZZERS})
set_tests_properties(fuzz_smoke PROPERTIES TIMEOUT 300)
