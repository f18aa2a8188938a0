# Sparse semantic node maps and relocalization by circle intersections (pure: Eigen-free).
digmap_library(reloc
  SOURCES semantic_map.cc map_file.cc node_index.cc tracker_types.cc tracker_support.cc
          filter_tracker.cc mean_merge_tracker.cc tracker.cc session_manager.cc
  DEPS digmap::grid absl::status absl::statusor absl::strings absl::synchronization)
