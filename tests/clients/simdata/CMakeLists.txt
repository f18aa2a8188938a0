digmap_test(simdata_test SOURCES truth_json_test.cc DEPS digmap::simdata digmap::sim)
