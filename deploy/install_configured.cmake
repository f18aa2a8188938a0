# Run by `cmake --install` (install(SCRIPT)): writes PREFIX/etc/digmap/digmapd.conf (the
# sample config, default_model_file set to the installed model) and
# PREFIX/lib/systemd/system/digmapd.service (ExecStart on the installed binary and config).
# With PREFIX /usr the config goes to /etc/digmap (as GNUInstallDirs' SYSCONFDIR does).
set(PREFIX "${CMAKE_INSTALL_PREFIX}")
set(CONFIG_DIR "${PREFIX}/etc/digmap")
if(PREFIX STREQUAL "/usr")
  set(CONFIG_DIR "/etc/digmap")
endif()
set(CONFIG "${CONFIG_DIR}/digmapd.conf")
set(staged "${DIGMAP_DEPLOY_BINARY_DIR}/installed")

set(model_line "default_model_file = ${PREFIX}/share/digmap/default_model.dm")
file(READ "${DIGMAP_DEPLOY_SOURCE_DIR}/digmapd.conf" conf)
string(REGEX REPLACE "\n# default_model_file = [^\n]*" "\n${model_line}" conf "${conf}")
string(FIND "${conf}" "${model_line}" found)
if(found LESS 0)
  message(FATAL_ERROR "deploy/digmapd.conf lacks the '# default_model_file = ...' line")
endif()
file(WRITE "${staged}/digmapd.conf" "${conf}")
configure_file("${DIGMAP_DEPLOY_SOURCE_DIR}/digmapd.service.in" "${staged}/digmapd.service"
               @ONLY)

file(INSTALL "${staged}/digmapd.conf" DESTINATION "${CONFIG_DIR}")
file(INSTALL "${staged}/digmapd.service" DESTINATION "${PREFIX}/lib/systemd/system")
