digmap_test(common_test SOURCES object_class_test.cc cancel_test.cc DEPS digmap::common)
