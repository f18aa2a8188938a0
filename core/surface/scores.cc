// Surface class scores.
#include "core/surface/scores.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace digmap::surface {

absl::Status SurfaceConfusion::Add(std::span<const std::uint8_t> predicted,
                                   std::span<const std::uint8_t> labels) {
  if (predicted.size() != labels.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat(predicted.size(), " predictions for ", labels.size(), " labels"));
  }
  const int k = num_classes_;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const int l = labels[i];
    if (l >= k) continue;
    const int p = predicted[i] < k ? predicted[i] : k;
    ++counts_[static_cast<std::size_t>(l) * (k + 1) + p];
    ++cells_;
  }
  return absl::OkStatus();
}

std::int64_t SurfaceConfusion::label_cells(int c) const {
  std::int64_t n = 0;
  for (int p = 0; p <= num_classes_; ++p) n += at(c, p);
  return n;
}

double SurfaceConfusion::accuracy() const {
  if (cells_ == 0) return NAN;
  std::int64_t right = 0;
  for (int c = 0; c < num_classes_; ++c) right += at(c, c);
  return static_cast<double>(right) / static_cast<double>(cells_);
}

double SurfaceConfusion::iou(int c) const {
  std::int64_t predicted = 0;
  for (int l = 0; l < num_classes_; ++l) predicted += at(l, c);
  const std::int64_t both = at(c, c);
  const std::int64_t either = label_cells(c) + predicted - both;
  return either > 0 ? static_cast<double>(both) / static_cast<double>(either) : NAN;
}

double SurfaceConfusion::mean_iou() const {
  double sum = 0.0;
  int n = 0;
  for (int c = 0; c < num_classes_; ++c) {
    const double v = iou(c);
    if (std::isnan(v)) continue;
    sum += v;
    ++n;
  }
  return n > 0 ? sum / n : NAN;
}

}  // namespace digmap::surface
