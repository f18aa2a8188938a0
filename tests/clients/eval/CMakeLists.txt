# The held-out-family protocol at a small scale, with thresholds (docs/evaluation.md).
digmap_test(generalization_test SOURCES generalization_test.cc
            DEPS digmap::eval digmap::simdata digmap::pipeline)
