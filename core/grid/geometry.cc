// Polygon and oriented-box helpers.
#include "core/grid/geometry.h"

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
