# deploy/: `cmake --install` to a temporary prefix and the installed daemon, config and probe.
if(TARGET digmapd AND TARGET digmap)
  add_test(NAME install_test
    COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_SOURCE_DIR}
            ${CMAKE_BINARY_DIR})
  set_tests_properties(install_test PROPERTIES TIMEOUT 120)
endif()

# scripts/install-deps.sh --runtime (the runtime image's packages) lists exactly the packages
# of the libraries digmapd and digmap link.
if(TARGET digmapd AND TARGET digmap)
  add_test(NAME runtime_packages_test
    COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/runtime_packages_test.sh ${PROJECT_SOURCE_DIR}
            $<TARGET_FILE:digmapd> $<TARGET_FILE:digmap>)
endif()

# deploy/k8s: the manifest's wiring, and its config run by the real daemon.
if(TARGET digmapd AND TARGET digmap)
  add_test(NAME k8s_manifest_test
    COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/k8s_test.sh ${PROJECT_SOURCE_DIR}
            $<TARGET_FILE:digmapd> $<TARGET_FILE:digmap>)
  set_tests_properties(k8s_manifest_test PROPERTIES TIMEOUT 60)
endif()
