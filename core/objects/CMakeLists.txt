# Header-only value types for detections.
add_library(digmap_objects INTERFACE)
add_library(digmap::objects ALIAS digmap_objects)
target_link_libraries(digmap_objects INTERFACE digmap::grid digmap::common)
