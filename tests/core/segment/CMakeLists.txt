digmap_test(segment_test
  SOURCES clusters_test.cc subclusters_test.cc groups_test.cc
  DEPS digmap::segment digmap::ground)
# Accuracy on the simulated site (needs digmap::sim from core/sim).
if(TARGET digmap::sim)
  digmap_test(perception_sim_test
    SOURCES perception_sim_test.cc
    DEPS digmap::segment digmap::ground digmap::sim)
endif()
