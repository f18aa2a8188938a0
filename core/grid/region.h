// Region iteration over the site grid: rectangles, circles, polygons and oriented boxes.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/grid/geometry.h"
#include "core/grid/site_grid.h"

namespace digmap {

// Calls fn(CellIndex) for every cell of the grid whose centre lies inside the region, row by
// row from the north, each cell once. Cells outside the grid are skipped. The visitors are
// templates so the per-cell call inlines.

// Cells with row0 <= row < row1, col0 <= col < col1 (clipped to the grid).
template <typename Fn>
void ForEachCellInRect(const SiteGrid& grid, int row0, int col0, int row1, int col1, Fn&& fn) {
  row0 = std::max(row0, 0);
  col0 = std::max(col0, 0);
  row1 = std::min(row1, grid.rows);
  col1 = std::min(col1, grid.cols);
  for (int r = row0; r < row1; ++r)
    for (int c = col0; c < col1; ++c) fn(CellIndex{r, c});
}

// Cells whose centre is within `radius` [m] of `center` (distance <= radius).
template <typename Fn>
void ForEachCellInCircle(const SiteGrid& grid, WorldPoint center, double radius, Fn&& fn) {
  if (!(radius >= 0.0)) return;
  const CellIndex cc = grid.CellAtUnchecked(center);
  const int reach = static_cast<int>(std::ceil(radius / grid.cell_size)) + 1;
  const double r2 = radius * radius;
  for (int r = std::max(cc.row - reach, 0); r <= std::min(cc.row + reach, grid.rows - 1); ++r) {
    for (int c = std::max(cc.col - reach, 0); c <= std::min(cc.col + reach, grid.cols - 1); ++c) {
      const WorldPoint p = grid.CellCenter({r, c});
      const double dx = p.x - center.x, dy = p.y - center.y;
      if (dx * dx + dy * dy <= r2) fn(CellIndex{r, c});
    }
  }
}

// Cells whose centre is inside `polygon` (even-odd rule), by scanline: O(cells + edges x rows).
template <typename Fn>
void ForEachCellInPolygon(const SiteGrid& grid, const Polygon& polygon, Fn&& fn) {
  if (polygon.size() < 3) return;
  // Work in local metres relative to the grid origin for precision.
  double min_y = polygon[0].y, max_y = polygon[0].y;
  for (const auto& p : polygon) {
    min_y = std::min(min_y, p.y);
    max_y = std::max(max_y, p.y);
  }
  const double top = grid.origin_y + grid.rows * grid.cell_size;
  const int r_first = std::max(0, static_cast<int>(std::floor((top - max_y) / grid.cell_size)));
  const int r_last =
      std::min(grid.rows - 1, static_cast<int>(std::floor((top - min_y) / grid.cell_size)));
  std::vector<double> xs;
  for (int r = r_first; r <= r_last; ++r) {
    const double y = top - (r + 0.5) * grid.cell_size;
    xs.clear();
    const std::size_t n = polygon.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const WorldPoint& a = polygon[i];
      const WorldPoint& b = polygon[j];
      if ((a.y > y) != (b.y > y)) xs.push_back(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
      // Columns whose centre x lies in [xs[k], xs[k+1]).
      const int c0 = std::max(
          0, static_cast<int>(std::ceil((xs[k] - grid.origin_x) / grid.cell_size - 0.5)));
      const int c1 = std::min(
          grid.cols - 1,
          static_cast<int>(std::ceil((xs[k + 1] - grid.origin_x) / grid.cell_size - 0.5)) - 1);
      for (int c = c0; c <= c1; ++c) fn(CellIndex{r, c});
    }
  }
}

// Cells whose centre is inside the oriented box.
template <typename Fn>
void ForEachCellInBox(const SiteGrid& grid, const OrientedBox& box, Fn&& fn) {
  ForEachCellInPolygon(grid, box.ToPolygon(), fn);
}

// Collecting forms, for callers that need the list.
[[nodiscard]] std::vector<CellIndex> CellsInCircle(const SiteGrid& grid, WorldPoint center,
                                                   double radius);
[[nodiscard]] std::vector<CellIndex> CellsInPolygon(const SiteGrid& grid, const Polygon& polygon);

}  // namespace digmap
