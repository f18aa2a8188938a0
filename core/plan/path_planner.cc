// Path queries: world <-> cells, A*, smoothing, occupied-area shares.
#include "core/plan/path_planner.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/plan/plan_failure.h"

namespace digmap::plan {
namespace {

absl::StatusOr<PlannedPath> PlanOne(const Costmap& cm, CellIndex s, CellIndex t, CostMode mode,
                                    const PathRequest& req, PlannerWorkspace& ws,
                                    const CancelToken& cancel) {
  SearchOptions opt;
  opt.mode = mode;
  const auto t0 = std::chrono::steady_clock::now();
  DIGMAP_ASSIGN_OR_RETURN(GridPath gp, AStar(cm, s, t, ws, opt, cancel));
  const auto t1 = std::chrono::steady_clock::now();
  PlannedPath p;
  p.search_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  p.cells = std::move(gp.cells);
  p.length_m = gp.length_m;
  p.cost = PathCost(cm, p.cells, CostMode::kSemantic);
  p.expansions = gp.expansions;
  std::vector<WorldPoint> centres;
  centres.reserve(p.cells.size());
  for (const CellIndex& c : p.cells) centres.push_back(cm.grid().CellCenter(c));
  p.occupied_share = OccupiedShare(cm, centres);
  if (req.smooth) {
    DIGMAP_ASSIGN_OR_RETURN(p.waypoints, SmoothPath(cm, p.cells, req.smoothing, cancel));
  } else {
    p.waypoints = std::move(centres);
  }
  p.smoothed_length_m = PolylineLength(p.waypoints);
  p.smoothed_occupied_share = OccupiedShare(cm, p.waypoints);
  p.smoothed_road_share = FlagShare(cm, p.waypoints, Costmap::kRoad);
  return p;
}

}  // namespace

double OccupiedShare(const Costmap& costmap, const std::vector<WorldPoint>& pts) {
  return FlagShare(costmap, pts, Costmap::kOccupied);
}

double FlagShare(const Costmap& costmap, const std::vector<WorldPoint>& pts, Costmap::Flag flag) {
  double inside = 0.0, total = 0.0;
  const double step = 0.05;
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const WorldPoint a = pts[i - 1], b = pts[i];
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
    for (int k = 0; k < n; ++k) {
      const double t = (k + 0.5) / n;
      const auto c = costmap.grid().CellAt({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)});
      if (c && (costmap.flags(*c) & flag)) inside += len / n;
    }
    total += len;
  }
  return total > 0.0 ? inside / total : 0.0;
}

absl::StatusOr<PathReport> PlanPath(const Costmap& costmap, const PathRequest& request,
                                    PlannerWorkspace& workspace, const CancelToken& cancel) {
  const SiteGrid& g = costmap.grid();
  const auto s = g.CellAt(request.start);
  if (!s)
    return PlanFailureStatus(
        PlanFailure::kStartOutside,
        absl::StrCat("start (", request.start.x, ", ", request.start.y, ") is outside the site"));
  const auto t = g.CellAt(request.goal);
  if (!t)
    return PlanFailureStatus(
        PlanFailure::kGoalOutside,
        absl::StrCat("goal (", request.goal.x, ", ", request.goal.y, ") is outside the site"));
  PathReport report;
  DIGMAP_ASSIGN_OR_RETURN(
      report.semantic, PlanOne(costmap, *s, *t, CostMode::kSemantic, request, workspace, cancel));
  if (request.compare_obstacle_only) {
    DIGMAP_ASSIGN_OR_RETURN(PlannedPath p, PlanOne(costmap, *s, *t, CostMode::kObstacleOnly,
                                                   request, workspace, cancel));
    report.obstacle_only = std::move(p);
  }
  return report;
}

}  // namespace digmap::plan
