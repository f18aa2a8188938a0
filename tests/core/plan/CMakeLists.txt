digmap_test(plan_test
  SOURCES astar_test.cc costmap_test.cc parking_test.cc
  DEPS digmap::plan)
if(TARGET digmap::sim)
  digmap_test(plan_sim_test
    SOURCES sim_semantic_test.cc
    DEPS digmap::plan digmap::sim absl::str_format)
endif()
