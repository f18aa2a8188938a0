// Outline of a set of grid cells as a polygon along cell edges (world coordinates).
#pragma once

#include <vector>

#include "core/grid/geometry.h"
#include "core/grid/site_grid.h"

namespace digmap::sim {

// The outer boundary of the largest 4-connected piece of `cells` (diagonal contacts do not
// join pieces), vertices at cell corners, collinear vertices removed. Holes are ignored.
// Empty for no cells.
[[nodiscard]] Polygon TraceCellOutline(const SiteGrid& grid, const std::vector<CellIndex>& cells);

}  // namespace digmap::sim
