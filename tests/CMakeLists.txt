# tests/: mirrors the source tree.
add_subdirectory(core)
add_subdirectory(server)
