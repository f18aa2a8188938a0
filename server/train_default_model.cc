// digmap-train-default: trains the default perception model on the simulated site and
// writes it to a file (the build runs it once; digmapd loads it with --default-model-file).
#include <chrono>
#include <cstdio>

#include "core/pipeline/training.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: digmap-train-default OUTPUT_FILE\n");
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto model = digmap::pipeline::TrainDefaultModel();
  if (!model.ok()) {
    std::fprintf(stderr, "training failed: %s\n", model.status().ToString().c_str());
    return 1;
  }
  if (auto st = model->SaveFile(argv[1]); !st.ok()) {
    std::fprintf(stderr, "cannot write %s: %s\n", argv[1], st.ToString().c_str());
    return 1;
  }
  std::printf("default model written to %s in %.1f s\n", argv[1],
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}
