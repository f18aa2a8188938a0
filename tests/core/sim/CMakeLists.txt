digmap_test(sim_test
  SOURCES site_simulator_test.cc outline_test.cc classic_identity_test.cc solids_test.cc
          families_test.cc sensor_test.cc terrain_test.cc layout_test.cc
  DEPS digmap::sim digmap::grid)
