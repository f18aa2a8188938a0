// World-frame geometry shared by all modules: polygons and oriented boxes.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "absl/functional/function_ref.h"
#include "core/grid/site_grid.h"

namespace digmap {

// A simple polygon in world coordinates, vertices in order, not closed (the last vertex
// connects to the first). Orientation is not prescribed.
using Polygon = std::vector<WorldPoint>;

// Signed area [m^2] (positive counter-clockwise). Computed relative to the first vertex so
// that world-magnitude coordinates keep their precision.
[[nodiscard]] double SignedArea(const Polygon& polygon);

// Even-odd point-in-polygon test.
[[nodiscard]] bool PolygonContains(const Polygon& polygon, WorldPoint p);

// Calls f(linear index) for every cell of `grid` whose centre PolygonContains, row by row
// (north first), west to east; O(rows spanned x vertices + cells found).
void ForEachCellInPolygon(const SiteGrid& grid, const Polygon& polygon,
                          absl::FunctionRef<void(std::int64_t)> f);

// Convex hull (counter-clockwise, no collinear points) of `points`; fewer than 3 distinct
// points give those points. Computed relative to the first point for precision.
[[nodiscard]] Polygon ConvexHull(std::vector<WorldPoint> points);

// A rectangle of `length` x `width` [m] centred at `center`, its length axis at `yaw` [rad]
// counter-clockwise from world +x (east).
struct OrientedBox {
  WorldPoint center;
  double length = 0.0;  // [m], along yaw
  double width = 0.0;   // [m], across yaw
  double yaw = 0.0;     // [rad]

  // Corners counter-clockwise, starting at rear-right.
  [[nodiscard]] std::array<WorldPoint, 4> Corners() const;
  [[nodiscard]] bool Contains(WorldPoint p) const;
  [[nodiscard]] Polygon ToPolygon() const;
};

}  // namespace digmap
