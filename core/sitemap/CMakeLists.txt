# What a site's queries read, derived from its flights: capture times, the latest flight's
# views, the fused semantic map and the sparse node map, downsampled views, surface labels.
digmap_library(sitemap
  SOURCES capture_time.cc latest_flight.cc fusion.cc site_maps.cc views.cc surface_labels.cc
          site_queries.cc
  DEPS digmap::fuse digmap::plan digmap::reloc digmap::surface digmap::ground digmap::objects
       digmap::grid digmap::common absl::status absl::statusor absl::function_ref
  PRIVATE_DEPS absl::strings)
