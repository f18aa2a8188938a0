// The union of a set of grid cells as valid polygons with holes (for GIS exports).
#pragma once

#include <vector>

#include "core/grid/geometry.h"
#include "core/grid/site_grid.h"

namespace digmap::exporting {

// One polygon of a cell union: a shell counter-clockwise, holes clockwise (the RFC 7946 and
// OGC right-hand rule), vertices in world coordinates on cell corners, not closed (the last
// vertex connects to the first), no collinear vertices.
struct CellPolygon {
  Polygon shell;
  std::vector<Polygon> holes;
};

// The union of the squares of `cells` (duplicates allowed; cells outside `grid` ignored),
// traced along the cell edges: one polygon per 4-connected component of the cells, so its
// interior is connected. Rings are simple: where a shell or hole would touch itself at a
// corner (cells meeting only diagonally) it is split there, which leaves a hole touching
// its shell, two holes or two polygons touching at single points only; the result is a
// valid OGC (multi)polygon whose area is exactly cells x cell_size^2. Polygons come in
// order of their first cell (row-major); O(cells log cells).
[[nodiscard]] std::vector<CellPolygon> CellUnionPolygons(const SiteGrid& grid,
                                                         const std::vector<CellIndex>& cells);

}  // namespace digmap::exporting
