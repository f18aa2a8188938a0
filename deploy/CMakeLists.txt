# deploy/: what `cmake --install` puts next to the binaries. The config and the systemd unit
# name installed paths, so they are written at install time, for the prefix given then
# (`cmake --install build --prefix DIR` may differ from CMAKE_INSTALL_PREFIX).
install(CODE "set(DIGMAP_DEPLOY_SOURCE_DIR \"${CMAKE_CURRENT_SOURCE_DIR}\")
set(DIGMAP_DEPLOY_BINARY_DIR \"${CMAKE_CURRENT_BINARY_DIR}\")")
install(SCRIPT install_configured.cmake)
install(FILES digmap.sysusers DESTINATION lib/sysusers.d RENAME digmap.conf)
install(FILES digmap.tmpfiles DESTINATION lib/tmpfiles.d RENAME digmap.conf)
