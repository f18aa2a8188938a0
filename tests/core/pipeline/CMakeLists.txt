digmap_test(pipeline_test
  SOURCES pipeline_test.cc surface_training_test.cc
  DEPS digmap::pipeline digmap::simdata digmap::sim)
