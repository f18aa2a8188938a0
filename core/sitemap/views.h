// Downsampled views of site rasters for clients: fused fields and surface classes at an
// integer scale that fits a pixel budget.
#pragma once

#include <cstdint>
#include <vector>

#include "core/fuse/fused_map.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"

namespace digmap::sitemap {

// A view of a grid at 1 / scale: rows = ceil(grid rows / scale), cols likewise.
struct ViewSize {
  int scale = 1;
  int rows = 0;
  int cols = 0;
};

// The smallest integer scale whose view of `grid` has at most `max_pixels` pixels
// (max_pixels <= 0: 4 Mi pixels).
[[nodiscard]] ViewSize ViewFor(const SiteGrid& grid, std::int64_t max_pixels);

// The field as bytes (round(255 * clamp(value, 0, 1))), each view pixel the maximum over
// its scale x scale block, so a small area stays visible when downsampled. Row-major,
// view.rows x view.cols. The field must have the grid's size the view was made for.
[[nodiscard]] std::vector<std::uint8_t> FieldView(const fuse::FusedField& field, ViewSize view);

// A class layer (class index per cell, NaN: none) as bytes: each view pixel the class of
// the top-left cell of its block, 255 where that cell has none. Row-major.
[[nodiscard]] std::vector<std::uint8_t> ClassView(const Layer& classes, ViewSize view);

}  // namespace digmap::sitemap
