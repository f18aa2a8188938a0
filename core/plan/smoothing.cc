// Collision-safe gradient-descent path smoothing.
#include "core/plan/smoothing.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/common/status_macros.h"

namespace digmap::plan {

absl::Status SmoothingParams::Validate() const {
  if (iterations < 0 || !(waypoint_spacing_m > 0.0) || !(w_smooth >= 0.0) || !(w_data >= 0.0) ||
      !(w_obstacle >= 0.0) || !(extra_clearance_m >= 0.0) || !(step > 0.0 && step <= 1.0) ||
      !(collision_step_m > 0.0))
    return absl::InvalidArgumentError(
        "SmoothingParams: iterations >= 0, spacing > 0, weights >= 0, 0 < step <= 1, "
        "collision_step_m > 0");
  return absl::OkStatus();
}

namespace {

// Integral of the soft cost (cell cost - 1) along a->b, sampled at `step_m`; +inf when a
// sample is lethal or off the grid.
double SoftCostAlong(const Costmap& costmap, WorldPoint a, WorldPoint b, double step_m) {
  const SiteGrid& g = costmap.grid();
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int n = std::max(1, static_cast<int>(std::ceil(len / step_m)));
  double sum = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const auto cell = g.CellAt({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)});
    if (!cell || costmap.IsLethal(*cell)) return std::numeric_limits<double>::infinity();
    sum += (costmap.Cost(*cell) - 1.0) * ((i == 0 || i == n) ? 0.5 : 1.0);
  }
  return sum * len / n;
}

}  // namespace

bool SegmentFree(const Costmap& costmap, WorldPoint a, WorldPoint b, double step_m) {
  (void)step_m;  // exact traversal; kept for API stability
  const SiteGrid& g = costmap.grid();
  // Continuous cell coordinates: u = column direction (east), v = row direction (south).
  const double top = g.origin_y + g.rows * g.cell_size;
  const double u0 = (a.x - g.origin_x) / g.cell_size, v0 = (top - a.y) / g.cell_size;
  const double u1 = (b.x - g.origin_x) / g.cell_size, v1 = (top - b.y) / g.cell_size;
  auto blocked = [&](int r, int c) {
    return r < 0 || r >= g.rows || c < 0 || c >= g.cols || costmap.IsLethal({r, c});
  };
  int c = static_cast<int>(std::floor(u0)), r = static_cast<int>(std::floor(v0));
  const int c_end = static_cast<int>(std::floor(u1)), r_end = static_cast<int>(std::floor(v1));
  if (blocked(r, c) || blocked(r_end, c_end)) return false;
  const double du = u1 - u0, dv = v1 - v0;
  const int sc = du > 0 ? 1 : (du < 0 ? -1 : 0), sr = dv > 0 ? 1 : (dv < 0 ? -1 : 0);
  const double inf = std::numeric_limits<double>::infinity();
  const double t_du = sc != 0 ? std::abs(1.0 / du) : inf, t_dv = sr != 0 ? std::abs(1.0 / dv) : inf;
  double t_u = sc > 0 ? (std::floor(u0) + 1 - u0) * t_du : (sc < 0 ? (u0 - std::floor(u0)) * t_du : inf);
  double t_v = sr > 0 ? (std::floor(v0) + 1 - v0) * t_dv : (sr < 0 ? (v0 - std::floor(v0)) * t_dv : inf);
  const int max_steps = std::abs(c_end - c) + std::abs(r_end - r) + 2;
  for (int i = 0; i < max_steps && (r != r_end || c != c_end); ++i) {
    if (std::abs(t_u - t_v) < 1e-12) {
      // Exactly through a cell corner: the segment only touches the two side cells at a
      // point (as an A* diagonal step does), so they are not entered.
      c += sc;
      r += sr;
      t_u += t_du;
      t_v += t_dv;
    } else if (t_u < t_v) {
      c += sc;
      t_u += t_du;
    } else {
      r += sr;
      t_v += t_dv;
    }
    if (t_u > 1.0 + 1e-12 && t_v > 1.0 + 1e-12 && (r != r_end || c != c_end)) break;
    if (blocked(r, c)) return false;
  }
  return true;
}

double PolylineLength(const std::vector<WorldPoint>& pts) {
  double l = 0.0;
  for (std::size_t i = 1; i < pts.size(); ++i)
    l += std::hypot(pts[i].x - pts[i - 1].x, pts[i].y - pts[i - 1].y);
  return l;
}

absl::StatusOr<std::vector<WorldPoint>> SmoothPath(const Costmap& costmap,
                                                   const std::vector<CellIndex>& cells,
                                                   const SmoothingParams& params,
                                                   const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  const SiteGrid& g = costmap.grid();
  std::vector<WorldPoint> pts;
  if (cells.empty()) return pts;
  // Waypoints: greedy, at most waypoint_spacing_m apart, each segment collision-free.
  const int max_skip = std::max(1, static_cast<int>(params.waypoint_spacing_m / g.cell_size));
  std::size_t i = 0;
  pts.push_back(g.CellCenter(cells[0]));
  while (i + 1 < cells.size()) {
    std::size_t j = std::min(cells.size() - 1, i + static_cast<std::size_t>(max_skip));
    // Shorten the skip until the straight segment is collision-free and crosses no more
    // soft cost than the cell chain it replaces.
    while (j > i + 1) {
      const WorldPoint a = g.CellCenter(cells[i]), b = g.CellCenter(cells[j]);
      if (SegmentFree(costmap, a, b, params.collision_step_m)) {
        double chain = 0.0;
        for (std::size_t k = i + 1; k <= j; ++k)
          chain += SoftCostAlong(costmap, g.CellCenter(cells[k - 1]), g.CellCenter(cells[k]),
                                 params.collision_step_m);
        if (SoftCostAlong(costmap, a, b, params.collision_step_m) <= chain + 1e-9) break;
      }
      --j;
    }
    pts.push_back(g.CellCenter(cells[j]));
    i = j;
  }
  if (pts.size() < 3) return pts;
  // Work in local metres (relative to the first point) for precision.
  const WorldPoint o = pts[0];
  std::vector<double> x(pts.size()), y(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k) {
    x[k] = pts[k].x - o.x;
    y[k] = pts[k].y - o.y;
  }
  const std::vector<double> x0 = x, y0 = y;
  auto world = [&](double lx, double ly) { return WorldPoint{o.x + lx, o.y + ly}; };
  auto clearance_at = [&](double lx, double ly) -> double {
    const auto c = g.CellAt(world(lx, ly));
    return c ? costmap.Clearance(*c) : 0.0;
  };
  const double h = g.cell_size;
  const double clearance_target = costmap.params().inflation_radius_m + params.extra_clearance_m;
  const double cstep = params.collision_step_m;
  const double soft_step = 0.5 * g.cell_size;
  for (int it = 0; it < params.iterations; ++it) {
    if (it % 16 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    double max_move = 0.0;
    for (std::size_t k = 1; k + 1 < x.size(); ++k) {
      double gx = params.w_smooth * (2 * x[k] - x[k - 1] - x[k + 1]) + params.w_data * (x[k] - x0[k]);
      double gy = params.w_smooth * (2 * y[k] - y[k - 1] - y[k + 1]) + params.w_data * (y[k] - y0[k]);
      if (params.w_obstacle > 0.0) {
        const double cl = clearance_at(x[k], y[k]);
        if (cl < clearance_target) {
          const double dx = (clearance_at(x[k] + h, y[k]) - clearance_at(x[k] - h, y[k])) / (2 * h);
          const double dy = (clearance_at(x[k], y[k] + h) - clearance_at(x[k], y[k] - h)) / (2 * h);
          const double pen = clearance_target - cl;
          gx -= params.w_obstacle * pen * dx;
          gy -= params.w_obstacle * pen * dy;
        }
      }
      const double nx = x[k] - params.step * gx, ny = y[k] - params.step * gy;
      if (nx == x[k] && ny == y[k]) continue;
      const WorldPoint p = world(nx, ny), prev = world(x[k - 1], y[k - 1]),
                       next = world(x[k + 1], y[k + 1]), cur = world(x[k], y[k]);
      const double after =
          SoftCostAlong(costmap, prev, p, soft_step) + SoftCostAlong(costmap, p, next, soft_step);
      if (!std::isfinite(after) || !SegmentFree(costmap, prev, p, cstep) ||
          !SegmentFree(costmap, p, next, cstep))
        continue;  // would touch a lethal cell
      const double before =
          SoftCostAlong(costmap, prev, cur, soft_step) + SoftCostAlong(costmap, cur, next, soft_step);
      if (after > before + 1e-9) continue;  // would cut into frequently occupied ground
      max_move = std::max(max_move, std::hypot(nx - x[k], ny - y[k]));
      x[k] = nx;
      y[k] = ny;
    }
    if (max_move < 1e-3) break;  // converged
  }
  for (std::size_t k = 0; k < pts.size(); ++k) pts[k] = world(x[k], y[k]);
  pts.back() = g.CellCenter(cells.back());
  return pts;
}

}  // namespace digmap::plan
