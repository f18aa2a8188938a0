digmap_test(reloc_test
  SOURCES tracker_test.cc semantic_map_test.cc map_file_test.cc session_manager_test.cc
  DEPS digmap::reloc)

# The Fig. 14 experiment: on a synthetic site always, on the simulator's drive when built.
if(TARGET digmap::sim)
  digmap_test(reloc_sim_test SOURCES reloc_sim_test.cc DEPS digmap::reloc digmap::sim)
  target_compile_definitions(reloc_sim_test PRIVATE DIGMAP_RELOC_HAVE_SIM)
else()
  digmap_test(reloc_sim_test SOURCES reloc_sim_test.cc DEPS digmap::reloc)
endif()
