// Orthophoto classification into a layer.
#include "core/pipeline/surface_training.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace digmap::pipeline {

const std::vector<std::string>& SurfaceClassNames() {
  static const std::vector<std::string> names(digmap::SurfaceClassNames().begin(),
                                               digmap::SurfaceClassNames().end());
  return names;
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
