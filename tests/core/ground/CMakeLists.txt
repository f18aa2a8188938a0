digmap_test(ground_test
  SOURCES ground_test.cc
  DEPS digmap::ground)
