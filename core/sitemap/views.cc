// Downsampled views.
#include "core/sitemap/views.h"

#include <algorithm>
#include <cmath>

namespace digmap::sitemap {

ViewSize ViewFor(const SiteGrid& grid, std::int64_t max_pixels) {
  const std::int64_t budget = max_pixels > 0 ? max_pixels : std::int64_t{4} << 20;
  ViewSize v;
  while (static_cast<std::int64_t>((grid.rows + v.scale - 1) / v.scale) *
             ((grid.cols + v.scale - 1) / v.scale) >
         budget) {
    ++v.scale;
  }
  v.rows = (grid.rows + v.scale - 1) / v.scale;
  v.cols = (grid.cols + v.scale - 1) / v.scale;
  return v;
}

std::vector<std::uint8_t> FieldView(const fuse::FusedField& field, ViewSize view) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(view.rows) * view.cols, 0);
  for (int r = 0; r < field.rows(); ++r) {
    std::uint8_t* row = out.data() + static_cast<std::size_t>(r / view.scale) * view.cols;
    for (int c = 0; c < field.cols(); ++c) {
      const auto v =
          static_cast<std::uint8_t>(std::lround(255.0f * std::clamp(field.At(r, c), 0.0f, 1.0f)));
      std::uint8_t& o = row[c / view.scale];
      if (v > o) o = v;
    }
  }
  return out;
}

std::vector<std::uint8_t> ClassView(const Layer& classes, ViewSize view) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(view.rows) * view.cols, 0xff);
  for (int r = 0; r < view.rows; ++r) {
    for (int c = 0; c < view.cols; ++c) {
      const float v = classes.at(r * view.scale, c * view.scale);
      if (!std::isnan(v)) out[static_cast<std::size_t>(r) * view.cols + c] = static_cast<std::uint8_t>(v);
    }
  }
  return out;
}

}  // namespace digmap::sitemap
