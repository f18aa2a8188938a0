# Run by `cmake --install` (install(SCRIPT)): writes PREFIX/etc/digmap/digmapd.conf (the
# sample config, the model files set to the installed ones) and
# PREFIX/lib/systemd/system/digmapd.service (ExecStart on the installed binary and config).
# With PREFIX /usr the config goes to /etc/digmap (as GNUInstallDirs' SYSCONFDIR does).
set(PREFIX "${CMAKE_INSTALL_PREFIX}")
set(CONFIG_DIR "${PREFIX}/etc/digmap")
if(PREFIX STREQUAL "/usr")
  set(CONFIG_DIR "/etc/digmap")
endif()
set(CONFIG "${CONFIG_DIR}/digmapd.conf")
set(staged "${DIGMAP_DEPLOY_BINARY_DIR}/installed")

# Turns the sample's commented "# KEY = ..." line into KEY = PREFIX/share/digmap/FILE.
function(set_installed_path key file)
  set(line "${key} = ${PREFIX}/share/digmap/${file}")
  string(REGEX REPLACE "\n# ${key} = [^\n]*" "\n${line}" out "${conf}")
  string(FIND "${out}" "${line}" found)
  if(found LESS 0)
    message(FATAL_ERROR "deploy/digmapd.conf lacks the '# ${key} = ...' line")
  endif()
  set(conf "${out}" PARENT_SCOPE)
endfunction()

file(READ "${DIGMAP_DEPLOY_SOURCE_DIR}/digmapd.conf" conf)
set_installed_path(default_model_file default_model.dm)
set_installed_path(default_surface_model_file default_surface_model.dsm)
file(WRITE "${staged}/digmapd.conf" "${conf}")
configure_file("${DIGMAP_DEPLOY_SOURCE_DIR}/digmapd.service.in" "${staged}/digmapd.service"
               @ONLY)

file(INSTALL "${staged}/digmapd.conf" DESTINATION "${CONFIG_DIR}")
file(INSTALL "${staged}/digmapd.service" DESTINATION "${PREFIX}/lib/systemd/system")
