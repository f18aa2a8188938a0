# digmap::eval: evaluation of flights against their truth and the held-out-family protocol,
# shared by digmap-eval and the generalization test.
digmap_library(eval
  SOURCES flight_eval.cc generalization.cc
  DEPS digmap::pipeline digmap::simdata digmap::classify digmap::sim
  PRIVATE_DEPS absl::strings absl::str_format)

# digmap-eval: the papers' evaluation protocol over simulated flights (in memory or from a
# folder written by digmap-sim).
digmap_executable(digmap-eval
  SOURCES eval_main.cc folder_input.cc
  DEPS digmap::eval digmap::pipeline digmap::simdata digmap::classify digmap::sim digmap::io
       absl::strings absl::str_format)

if(DIGMAP_BUILD_TESTS)
  # Smoke run of the protocol on a short simulation (a few seconds).
  add_test(NAME digmap_eval_smoke
           COMMAND digmap-eval --days 3 --holdout-days 1 --trees 10 --json -)
  set_tests_properties(digmap_eval_smoke PROPERTIES TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "\"mean_object_iou_same\": 0\\.[3-9]")
endif()
