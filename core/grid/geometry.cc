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
