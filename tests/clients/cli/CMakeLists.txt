# The CLI as an operator runs it: against a real digmapd, on the simulator's files.
if(TARGET digmap AND TARGET digmapd AND TARGET digmap-sim)
  add_test(NAME cli_test
    COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:digmap>
            $<TARGET_FILE:digmapd> $<TARGET_FILE:digmap-sim> ${DIGMAP_DEFAULT_MODEL})
  set_tests_properties(cli_test PROPERTIES TIMEOUT 300)
endif()
