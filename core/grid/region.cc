// Collecting forms of the region visitors.
#include "core/grid/region.h"

namespace digmap {

std::vector<CellIndex> CellsInCircle(const SiteGrid& grid, WorldPoint center, double radius) {
  std::vector<CellIndex> out;
  ForEachCellInCircle(grid, center, radius, [&](CellIndex c) { out.push_back(c); });
  return out;
}

std::vector<CellIndex> CellsInPolygon(const SiteGrid& grid, const Polygon& polygon) {
  std::vector<CellIndex> out;
  ForEachCellInPolygon(grid, polygon, [&](CellIndex c) { out.push_back(c); });
  return out;
}

}  // namespace digmap
