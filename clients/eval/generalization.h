// digmap-eval --generalization: the held-out-family protocol. Simulated sites of several
// families (objects, terrain and sensor drawn together per family); for each family, a model
// trained on the other families is tested on it (held out); a model trained on every family
// but one site of each is tested on those sites (same distribution); a model trained on all
// of them (the default model's recipe) is tested on outside folders (--foreign), which are
// never trained or tuned on.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace digmap::eval {

struct GeneralizationOptions {
  std::vector<int> families = {0, 1, 2, 3};
  int sites_per_family = 3;
  int days = 3;
  double width_m = 160.0;
  double height_m = 120.0;
  std::uint64_t seed = 1;
  int trees = 100;
  int max_depth = 20;        // forest parameters (classify::ForestParams)
  int min_samples = 2;
  int active_vars = 0;
  int threads = 2;
  std::vector<std::string> foreign;  // folders in the digmap-sim / forge layout
  std::string json_path;             // "" none, "-" stdout
  std::string write_model;           // the all-families model, when set
  bool confusion = false;            // print the pooled confusion matrices
  // Feature groups zeroed on every node before training and testing (an ablation):
  // eigen, dims, heightbins, angles, slices, shape, ratios, structure.
  std::vector<std::string> drop_features;
};

// Runs the protocol and prints its tables; returns the process exit code.
int RunGeneralization(const GeneralizationOptions& options);

}  // namespace digmap::eval
