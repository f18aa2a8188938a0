# clients/: the CLI, the site simulator and the Python client.
foreach(client sim cli eval)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${client}/CMakeLists.txt)
    add_subdirectory(${client})
  endif()
endforeach()
