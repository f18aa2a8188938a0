// Cell windows: the sub-rectangle of a site grid that an export covers.
#pragma once

#include "absl/status/statusor.h"
#include "core/grid/site_grid.h"

namespace digmap::exporting {

// Rows [row, row + rows) and columns [col, col + cols) of a site grid (row 0 north).
struct CellWindow {
  int row = 0;
  int col = 0;
  int rows = 0;  // [cells]
  int cols = 0;  // [cells]

  friend bool operator==(const CellWindow&, const CellWindow&) = default;
};

// The whole grid as a window.
[[nodiscard]] inline CellWindow FullWindow(const SiteGrid& grid) {
  return {0, 0, grid.rows, grid.cols};
}

// The grid of `window` inside `grid`: same CRS and cell size, `window.rows` x `window.cols`
// cells, origin at the window's south-west corner, so its GeoTransform() is the site's
// shifted by (col, row) cells. INVALID_ARGUMENT when the window is empty or leaves the grid.
[[nodiscard]] absl::StatusOr<SiteGrid> WindowGrid(const SiteGrid& grid, const CellWindow& window);

// The smallest window holding every cell that meets the world rectangle
// [min_x, max_x] x [min_y, max_y] [m], clipped to the grid. INVALID_ARGUMENT when the
// rectangle is not finite, inverted, or misses the grid.
[[nodiscard]] absl::StatusOr<CellWindow> WindowFromBounds(const SiteGrid& grid, double min_x,
                                                          double min_y, double max_x, double max_y);

}  // namespace digmap::exporting
