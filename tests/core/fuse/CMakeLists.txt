digmap_test(fuse_test
  SOURCES edt_test.cc potential_field_test.cc fused_map_test.cc semantic_regions_test.cc
  DEPS digmap::fuse)
