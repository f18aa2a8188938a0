# The Python client as a user installs it: pip into a fresh venv (the fixture), then its
# examples and its end-to-end test against a real digmapd, run by the venv's python from
# outside the checkout.
set(venv ${CMAKE_CURRENT_BINARY_DIR}/venv)
add_test(NAME python_client_install_test
  COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_SOURCE_DIR} ${venv})
set_tests_properties(python_client_install_test PROPERTIES TIMEOUT 180
  FIXTURES_SETUP python_client_venv)

if(TARGET digmapd AND TARGET digmap-sim)
  add_test(NAME python_client_examples_test
    COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/examples_test.sh ${PROJECT_SOURCE_DIR} ${venv}
            $<TARGET_FILE:digmapd> $<TARGET_FILE:digmap-sim>
            ${DIGMAP_DEFAULT_MODEL})
  set_tests_properties(python_client_examples_test PROPERTIES TIMEOUT 300
    FIXTURES_REQUIRED python_client_venv)

  add_test(NAME python_e2e_test
    COMMAND ${venv}/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/python_e2e_test.py
            --digmapd $<TARGET_FILE:digmapd> --digmap-sim $<TARGET_FILE:digmap-sim>
            --default-model ${DIGMAP_DEFAULT_MODEL}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python_e2e_test PROPERTIES TIMEOUT 300
    FIXTURES_REQUIRED python_client_venv)
endif()
