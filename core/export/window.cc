// Cell windows of a site grid.
#include "core/export/window.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace digmap::exporting {

absl::StatusOr<SiteGrid> WindowGrid(const SiteGrid& grid, const CellWindow& window) {
  if (window.rows < 1 || window.cols < 1 || window.row < 0 || window.col < 0 ||
      window.row > grid.rows - window.rows || window.col > grid.cols - window.cols) {
    return absl::InvalidArgumentError(absl::StrCat(
        "window rows ", window.row, "+", window.rows, ", cols ", window.col, "+", window.cols,
        " is empty or leaves the ", grid.rows, " x ", grid.cols, " cell grid"));
  }
  SiteGrid sub = grid;
  sub.rows = window.rows;
  sub.cols = window.cols;
  sub.origin_x = grid.origin_x + window.col * grid.cell_size;
  sub.origin_y = grid.origin_y + (grid.rows - window.row - window.rows) * grid.cell_size;
  return sub;
}

absl::StatusOr<CellWindow> WindowFromBounds(const SiteGrid& grid, double min_x, double min_y,
                                            double max_x, double max_y) {
  if (!std::isfinite(min_x) || !std::isfinite(min_y) || !std::isfinite(max_x) ||
      !std::isfinite(max_y) || min_x > max_x || min_y > max_y) {
    return absl::InvalidArgumentError(absl::StrCat("bounds x ", min_x, "..", max_x, ", y ", min_y,
                                                   "..", max_y, " are not finite or inverted"));
  }
  const double north = grid.origin_y + grid.height_m();
  // Columns and rows in double first: no int overflow for far-away bounds.
  const double c0 = std::floor((min_x - grid.origin_x) / grid.cell_size);
  const double c1 = std::floor((max_x - grid.origin_x) / grid.cell_size);
  const double r0 = std::floor((north - max_y) / grid.cell_size);
  const double r1 = std::floor((north - min_y) / grid.cell_size);
  if (c1 < 0 || r1 < 0 || c0 >= grid.cols || r0 >= grid.rows) {
    return absl::InvalidArgumentError(absl::StrCat("bounds x ", min_x, "..", max_x, ", y ", min_y,
                                                   "..", max_y, " miss the site"));
  }
  const int col0 = static_cast<int>(std::max(c0, 0.0));
  const int col1 = static_cast<int>(std::min(c1, grid.cols - 1.0));
  const int row0 = static_cast<int>(std::max(r0, 0.0));
  const int row1 = static_cast<int>(std::min(r1, grid.rows - 1.0));
  return CellWindow{row0, col0, row1 - row0 + 1, col1 - col0 + 1};
}

}  // namespace digmap::exporting
