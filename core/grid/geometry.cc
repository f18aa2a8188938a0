// Polygon and oriented-box helpers.
#include "core/grid/geometry.h"

#include <algorithm>
#include <cmath>

namespace digmap {

double SignedArea(const Polygon& polygon) {
  if (polygon.size() < 3) return 0.0;
  const WorldPoint o = polygon.front();
  double twice = 0.0;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const WorldPoint& a = polygon[i];
    const WorldPoint& b = polygon[(i + 1) % polygon.size()];
    twice += (a.x - o.x) * (b.y - o.y) - (b.x - o.x) * (a.y - o.y);
  }
  return 0.5 * twice;
}

bool PolygonContains(const Polygon& polygon, WorldPoint p) {
  bool inside = false;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const WorldPoint& a = polygon[i];
    const WorldPoint& b = polygon[j];
    if ((a.y > p.y) != (b.y > p.y)) {
      const double x_cross = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
      if (p.x < x_cross) inside = !inside;
    }
  }
  return inside;
}

void ForEachCellInPolygon(const SiteGrid& grid, const Polygon& polygon,
                          absl::FunctionRef<void(std::int64_t)> f) {
  const std::size_t n = polygon.size();
  if (n < 3) return;
  double ymin = polygon[0].y, ymax = polygon[0].y;
  for (const WorldPoint& v : polygon) {
    ymin = std::min(ymin, v.y);
    ymax = std::max(ymax, v.y);
  }
  if (!std::isfinite(ymin) || !std::isfinite(ymax)) return;
  // Rows whose centre y lies in [ymin, ymax] (centre y = origin_y + (rows - row - 0.5) cs).
  const double cs = grid.cell_size;
  // Clamped as doubles before the casts (far-away vertices must not overflow an int).
  auto clamp_index = [](double v, int hi) {
    return static_cast<int>(std::clamp(v, -1.0, static_cast<double>(hi)));
  };
  const int row0 = std::max(
      0, clamp_index(std::floor(grid.rows - 0.5 - (ymax - grid.origin_y) / cs), grid.rows));
  const int row1 =
      std::min(grid.rows - 1,
               clamp_index(std::ceil(grid.rows - 0.5 - (ymin - grid.origin_y) / cs), grid.rows));
  std::vector<double> xs;
  for (int row = row0; row <= row1; ++row) {
    const double y = grid.origin_y + (grid.rows - row - 0.5) * cs;
    xs.clear();
    // The same crossings as PolygonContains: a centre is inside when an odd number of them
    // lie east of it, i.e. in [xs[2k], xs[2k + 1]) of the sorted crossings.
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const WorldPoint& a = polygon[i];
      const WorldPoint& b = polygon[j];
      if ((a.y > y) != (b.y > y)) xs.push_back(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
      // Columns whose centre x = origin_x + (col + 0.5) cs lies in [xs[k], xs[k + 1]).
      const double c0 = std::ceil((xs[k] - grid.origin_x) / cs - 0.5);
      const double c1 = std::ceil((xs[k + 1] - grid.origin_x) / cs - 0.5) - 1.0;
      const int col0 = std::max(0, clamp_index(c0, grid.cols));
      const int col1 = std::min(grid.cols - 1, clamp_index(c1, grid.cols));
      const std::int64_t base = static_cast<std::int64_t>(row) * grid.cols;
      for (int col = col0; col <= col1; ++col) f(base + col);
    }
  }
}

Polygon ConvexHull(std::vector<WorldPoint> points) {
  std::sort(points.begin(), points.end(),
            [](const WorldPoint& a, const WorldPoint& b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  if (points.size() < 3) return points;
  const WorldPoint o = points.front();
  auto cross = [&](const WorldPoint& a, const WorldPoint& b, const WorldPoint& c) {
    return ((b.x - o.x) - (a.x - o.x)) * ((c.y - o.y) - (a.y - o.y)) -
           ((b.y - o.y) - (a.y - o.y)) * ((c.x - o.x) - (a.x - o.x));
  };
  Polygon hull(2 * points.size());
  std::size_t k = 0;
  for (const auto& p : points) {  // lower hull
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0) --k;
    hull[k++] = p;
  }
  for (std::size_t i = points.size() - 1, t = k + 1; i-- > 0;) {  // upper hull
    while (k >= t && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

std::array<WorldPoint, 4> OrientedBox::Corners() const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double hl = 0.5 * length, hw = 0.5 * width;
  auto at = [&](double u, double v) {
    return WorldPoint{center.x + u * c - v * s, center.y + u * s + v * c};
  };
  return {at(-hl, -hw), at(hl, -hw), at(hl, hw), at(-hl, hw)};
}

bool OrientedBox::Contains(WorldPoint p) const {
  const double dx = p.x - center.x, dy = p.y - center.y;
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double u = dx * c + dy * s;
  const double v = -dx * s + dy * c;
  return std::abs(u) <= 0.5 * length && std::abs(v) <= 0.5 * width;
}

Polygon OrientedBox::ToPolygon() const {
  const auto c = Corners();
  return Polygon(c.begin(), c.end());
}

}  // namespace digmap
