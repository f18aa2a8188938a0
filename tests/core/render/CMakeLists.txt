digmap_test(render_test SOURCES render_test.cc DEPS digmap::render opencv_imgcodecs)
