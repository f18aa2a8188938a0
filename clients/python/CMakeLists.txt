# clients/python: target python_client installs the client into build/clients/python/venv
# (make_venv.sh: a fresh venv, pip install offline). Not part of `all`: scripts/demo.sh builds
# it; the tests make their own venv (tests/clients/python).
file(GLOB_RECURSE py_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/digmap_client/*.py)
file(GLOB protos CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/proto/digmap/v1/*.proto)
set(DIGMAP_PYTHON_VENV ${CMAKE_CURRENT_BINARY_DIR}/venv CACHE INTERNAL "the client's venv")
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/venv.stamp
  COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/make_venv.sh ${DIGMAP_PYTHON_VENV}
  COMMAND ${CMAKE_COMMAND} -E touch ${CMAKE_CURRENT_BINARY_DIR}/venv.stamp
  DEPENDS make_venv.sh setup.py pyproject.toml README.md ${py_sources} ${protos}
          ${PROJECT_SOURCE_DIR}/proto/grpc/health/v1/health.proto
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "Installing the Python client into ${DIGMAP_PYTHON_VENV}")
add_custom_target(python_client DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/venv.stamp)
