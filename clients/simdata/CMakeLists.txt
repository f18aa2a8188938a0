# digmap::simdata: what the simulator gives the tools (never digmapd): the truth of simulated
# days, the default models trained on them, the simulator's truth JSON.
digmap_library(simdata
  SOURCES default_models.cc training_set.cc truth_json.cc
  DEPS digmap::pipeline digmap::sim digmap::surface digmap::common absl::status absl::statusor
  PRIVATE_DEPS digmap::ground absl::strings absl::str_format)

digmap_executable(digmap-train-default SOURCES train_default_model.cc DEPS digmap::simdata)

# The default models, trained once at build time on the simulated site (a few seconds), so a
# fresh daemon classifies out of the box. digmapd finds them beside its build tree
# (<build>/default_model.dm) or in <prefix>/share/digmap after `cmake --install`.
set(DIGMAP_DEFAULT_MODEL ${CMAKE_BINARY_DIR}/default_model.dm CACHE INTERNAL "default model")
set(DIGMAP_DEFAULT_SURFACE_MODEL ${CMAKE_BINARY_DIR}/default_surface_model.dsm
    CACHE INTERNAL "default surface model")
add_custom_command(OUTPUT ${DIGMAP_DEFAULT_MODEL} ${DIGMAP_DEFAULT_SURFACE_MODEL}
  COMMAND digmap-train-default ${DIGMAP_DEFAULT_MODEL} ${DIGMAP_DEFAULT_SURFACE_MODEL}
  DEPENDS digmap-train-default
  COMMENT "Training the default models on the simulated site")
add_custom_target(default_model ALL DEPENDS ${DIGMAP_DEFAULT_MODEL} ${DIGMAP_DEFAULT_SURFACE_MODEL})

install(TARGETS digmap-train-default RUNTIME DESTINATION bin)
install(FILES ${DIGMAP_DEFAULT_MODEL} ${DIGMAP_DEFAULT_SURFACE_MODEL} DESTINATION share/digmap)
