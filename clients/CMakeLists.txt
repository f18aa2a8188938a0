# clients/: the CLI, the site simulator, the tools built on it and the Python client.
foreach(client simdata cli sim eval python)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${client}/CMakeLists.txt AND NOT client IN_LIST DIGMAP_SKIP_MODULES)
    add_subdirectory(${client})
  endif()
endforeach()
