# The per-flight perception chain, evaluation metrics and model training.
digmap_library(pipeline
  SOURCES perception.cc evaluation.cc training.cc surface_training.cc site_training.cc labelling.cc
  DEPS digmap::classify digmap::segment digmap::ground digmap::surface digmap::objects
       digmap::grid digmap::common absl::status absl::statusor
  PRIVATE_DEPS absl::strings absl::str_format)
