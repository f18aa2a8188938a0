// Default surface model from the simulator; orthophoto classification into a layer.
#include "core/pipeline/surface_training.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/ground/ground.h"

namespace digmap::pipeline {

const std::vector<std::string>& SurfaceClassNames() {
  static const std::vector<std::string> names = {"soil",    "road",     "vegetation", "building",
                                                 "vehicle", "material", "sediment",   "other"};
  static_assert(static_cast<int>(sim::Surface::kOther) == 7);
  return names;
}

sim::SimConfig DefaultSurfaceSimConfig() {
  sim::SimConfig cfg = sim::SimConfig::Default();
  cfg.with_ortho = true;
  cfg.num_days = 4;
  return cfg;
}

absl::StatusOr<surface::ColourDepthClassifier> TrainDefaultSurfaceModel(
    const sim::SimConfig& config, const surface::ColourDepthParams& params) {
  if (!config.with_ortho) return absl::InvalidArgumentError("the config renders no orthophoto");
  auto sim = sim::SiteSimulator::Create(config);
  if (!sim.ok()) return sim.status();
  auto model = surface::ColourDepthClassifier::Create(params, SurfaceClassNames());
  if (!model.ok()) return model.status();
  sim::DayFlight day;
  Layer hag;
  for (int d = 0; d < config.num_days; ++d) {
    if (auto st = sim->DayInto(d, &day); !st.ok()) return st;
    const Layer& top = day.dem.Has("max") ? day.dem.at("max") : day.dem.at("elevation");
    const Layer& ground = day.truth.ground;
    if (auto st = ground::ComputeHeightAboveGround(top, ground, ground, hag); !st.ok()) return st;
    const surface::ColourDepthImage image{day.ortho->rows, day.ortho->cols, day.ortho->rgb, &hag};
    if (auto st = model->Train(image, day.ortho->surface); !st.ok()) return st;
  }
  return model;
}

absl::StatusOr<Layer> ClassifySurface(const surface::ColourDepthClassifier& model,
                                      std::span<const std::uint8_t> rgb,
                                      std::span<const std::uint8_t> covered,
                                      const Layer& height_above_ground) {
  const int rows = height_above_ground.rows(), cols = height_above_ground.cols();
  const auto n = static_cast<std::size_t>(height_above_ground.size());
  if (covered.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("coverage holds ", covered.size(), " cells, the heights ", n));
  }
  auto labels = model.Classify({rows, cols, rgb, &height_above_ground});
  if (!labels.ok()) return labels.status();
  Layer out(rows, cols);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t l = (*labels)[i];
    if (covered[i] && l != surface::kUndefined) out.data()[i] = static_cast<float>(l);
  }
  return out;
}

}  // namespace digmap::pipeline
