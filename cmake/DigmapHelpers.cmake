# Helpers that give every digmap target the same language level and warnings.
include(GoogleTest)

# digmap_warnings(<target>): -Wall -Wextra -Wpedantic, -Werror when DIGMAP_WERROR.
function(digmap_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(DIGMAP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# digmap_library(<name> SOURCES ... [DEPS ...] [PRIVATE_DEPS ...])
# Defines target digmap_<name> with alias digmap::<name>; includes are rooted at the repo.
function(digmap_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(digmap_${name} ${ARG_SOURCES})
  add_library(digmap::${name} ALIAS digmap_${name})
  target_include_directories(digmap_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_features(digmap_${name} PUBLIC cxx_std_20)
  digmap_warnings(digmap_${name})
  target_link_libraries(digmap_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# digmap_executable(<name> SOURCES ... [DEPS ...])
function(digmap_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_features(${name} PRIVATE cxx_std_20)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  digmap_warnings(${name})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
endfunction()

# digmap_test(<name> SOURCES ... [DEPS ...] [LABELS ...] [TIMEOUT seconds] [LAUNCHER ...])
# A GoogleTest binary whose cases ctest lists one by one (gtest_discover_tests, named
# "<name>.<Suite>.<Case>", each run in its own process from the build dir) with a timeout
# per case (default 300 s). LAUNCHER: a command the binary runs under, for the listing and
# the runs alike (e.g. "env;TSAN_OPTIONS=...").
function(digmap_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS;LAUNCHER" ${ARGN})
  digmap_executable(${name} SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS} GTest::gtest GTest::gmock
                    GTest::gtest_main)
  if(ARG_LAUNCHER)
    set_target_properties(${name} PROPERTIES CROSSCOMPILING_EMULATOR "${ARG_LAUNCHER}")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set(properties TIMEOUT ${ARG_TIMEOUT})
  if(ARG_LABELS)
    list(APPEND properties LABELS "${ARG_LABELS}")
  endif()
  gtest_discover_tests(${name} TEST_PREFIX "${name}." EXTRA_ARGS --gtest_brief=1
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} DISCOVERY_TIMEOUT 60
                       PROPERTIES ${properties})
endfunction()

# digmap_benchmark(<name> SOURCES ... [DEPS ...])
function(digmap_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  if(DIGMAP_BUILD_BENCHMARKS)
    digmap_executable(${name} SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS} benchmark::benchmark)
  endif()
endfunction()
