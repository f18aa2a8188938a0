// digmap-train-default: trains the default perception model and the default surface model
// on the simulator and writes them to files (the build runs it once; digmapd loads them).
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

#include "clients/simdata/default_models.h"

namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: digmap-train-default MODEL_FILE SURFACE_MODEL_FILE\n");
    return 2;
  }
  auto t0 = std::chrono::steady_clock::now();
  auto model = digmap::simdata::TrainDefaultModel();
  if (!model.ok()) {
    std::fprintf(stderr, "training failed: %s\n", model.status().ToString().c_str());
    return 1;
  }
  if (auto st = model->SaveFile(argv[1]); !st.ok()) {
    std::fprintf(stderr, "cannot write %s: %s\n", argv[1], st.ToString().c_str());
    return 1;
  }
  std::printf("default model written to %s in %.1f s\n", argv[1], SecondsSince(t0));
  t0 = std::chrono::steady_clock::now();
  auto surface = digmap::simdata::TrainDefaultSurfaceModel();
  if (!surface.ok()) {
    std::fprintf(stderr, "surface training failed: %s\n", surface.status().ToString().c_str());
    return 1;
  }
  const std::string bytes = surface->Serialize();
  std::ofstream out(argv[2], std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) {
    std::fprintf(stderr, "cannot write %s\n", argv[2]);
    return 1;
  }
  std::printf("default surface model written to %s in %.1f s\n", argv[2], SecondsSince(t0));
  return 0;
}
