// Nearest free cell.
#include "core/plan/snap.h"

#include <cmath>
#include <limits>

#include "core/grid/region.h"

namespace digmap::plan {

WorldPoint SnapToFree(const Costmap& costmap, WorldPoint p, double radius_m) {
  const SiteGrid& g = costmap.grid();
  auto cell = g.CellAt(p);
  if (cell && !costmap.IsLethal(*cell)) return p;
  double best = std::numeric_limits<double>::infinity();
  WorldPoint out = p;
  ForEachCellInCircle(g, p, radius_m, [&](CellIndex c) {
    if (costmap.IsLethal(c)) return;
    const WorldPoint q = g.CellCenter(c);
    const double d = std::hypot(q.x - p.x, q.y - p.y);
    if (d < best) {
      best = d;
      out = q;
    }
  });
  return out;
}

}  // namespace digmap::plan
