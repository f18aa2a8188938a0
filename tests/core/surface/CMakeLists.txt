digmap_test(surface_test SOURCES colour_depth_test.cc scores_test.cc DEPS digmap::surface)
# Accuracy on the simulator's orthophotos (the simulator renders them with surface truth).
if(TARGET digmap::sim)
  digmap_test(surface_sim_test SOURCES surface_sim_test.cc DEPS digmap::surface digmap::sim)
endif()
