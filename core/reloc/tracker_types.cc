// Circle intersections, heading arcs and the shared candidate rules.
#include "core/reloc/tracker_types.h"

#include <cmath>

#include "core/reloc/tracker_support.h"

namespace digmap::reloc {

using tracker_internal::Hypot;
using tracker_internal::kPi;
using tracker_internal::Wrap;

CircleIntersection IntersectCircles(WorldPoint c1, double r1, WorldPoint c2, double r2,
                                    double slack_m) {
  CircleIntersection out;
  const double dx = c2.x - c1.x, dy = c2.y - c1.y;
  const double d = Hypot(dx, dy);
  if (!(d > 1e-12)) return out;
  const double ux = dx / d, uy = dy / d;
  auto along = [&](double s) { return WorldPoint{c1.x + ux * s, c1.y + uy * s}; };
  if (d > r1 + r2) {
    const double miss = d - (r1 + r2);
    if (miss > slack_m) return out;
    out.count = 1;
    out.points[0] = out.points[1] = along(r1 + 0.5 * miss);
    return out;
  }
  if (d < std::abs(r1 - r2)) {
    const double miss = std::abs(r1 - r2) - d;
    if (miss > slack_m) return out;
    out.count = 1;
    out.points[0] = out.points[1] =
        r1 > r2 ? along(0.5 * (r1 + d + r2)) : along(0.5 * (d - r2 - r1));
    return out;
  }
  const double a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d);
  const double h = std::sqrt(std::max(0.0, r1 * r1 - a * a));
  const WorldPoint base = along(a);
  out.points[0] = {base.x - uy * h, base.y + ux * h};
  out.points[1] = {base.x + uy * h, base.y - ux * h};
  out.count = h > 1e-9 ? 2 : 1;
  return out;
}

HeadingArc LeftRightHeadingArc(WorldPoint p, WorldPoint left, WorldPoint right) {
  const double a = std::atan2(left.y - p.y, left.x - p.x);
  const double b = std::atan2(right.y - p.y, right.x - p.x);
  const double c1 = a - 0.5 * kPi;  // headings with `left` on the left: c1 +- pi/2
  const double c2 = b + 0.5 * kPi;  // headings with `right` on the right: c2 +- pi/2
  const double delta = Wrap(c2 - c1);
  return {Wrap(c1 + 0.5 * delta), 0.5 * (kPi - std::abs(delta))};
}

absl::Status CandidateParams::Validate() const {
  if (initial_score < 0 || repeat_bonus < 0 || decay < 0) {
    return absl::InvalidArgumentError("scores must be >= 0");
  }
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!pos(merge_distance_m)) return absl::InvalidArgumentError("merge_distance_m must be > 0");
  if (!nonneg(range_slack_m)) return absl::InvalidArgumentError("range_slack_m must be >= 0");
  if (!pos(min_heading_sigma_rad)) {
    return absl::InvalidArgumentError("min_heading_sigma_rad must be > 0");
  }
  if (!pos(heading_gate_sigmas)) {
    return absl::InvalidArgumentError("heading_gate_sigmas must be > 0");
  }
  if (!nonneg(heading_margin_rad)) {
    return absl::InvalidArgumentError("heading_margin_rad must be >= 0");
  }
  if (max_candidates < 1) return absl::InvalidArgumentError("max_candidates must be >= 1");
  return absl::OkStatus();
}

}  // namespace digmap::reloc
