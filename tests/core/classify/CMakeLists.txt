digmap_test(classify_test
  SOURCES features_test.cc birdseye_test.cc forest_test.cc class_weights_test.cc calibration_test.cc
  DEPS digmap::classify)
