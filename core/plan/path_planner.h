// Path queries in world coordinates: A*, smoothing, and the semantic vs obstacle-only report.
#pragma once

#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/grid/site_grid.h"
#include "core/plan/astar.h"
#include "core/plan/costmap.h"
#include "core/plan/smoothing.h"

namespace digmap::plan {

struct PathRequest {
  WorldPoint start;
  WorldPoint goal;
  bool smooth = true;
  bool compare_obstacle_only = true;  // also plan without the semantic layer, for the report
  SmoothingParams smoothing;
};

struct PlannedPath {
  std::vector<CellIndex> cells;       // A* cells (start .. goal)
  std::vector<WorldPoint> waypoints;  // smoothed (or the cell centres when not smoothed)
  double length_m = 0.0;              // A* path length [m]
  double cost = 0.0;                  // A* cost under the semantic cost (before smoothing)
  double smoothed_length_m = 0.0;     // length of `waypoints` [m]
  std::int64_t expansions = 0;
  double search_ms = 0.0;
  // Share of the path length inside frequently occupied areas (Costmap::kOccupied), for
  // the A* cells and for the smoothed waypoints.
  double occupied_share = 0.0;
  double smoothed_occupied_share = 0.0;
  // Share of the smoothed path's length on road cells (Costmap::kRoad; 0 without a road
  // layer).
  double smoothed_road_share = 0.0;
};

struct PathReport {
  PlannedPath semantic;                      // uses the semantic soft cost
  std::optional<PlannedPath> obstacle_only;  // lethal cells only (when asked)
};

// Typed failures as in AStar (plan_failure.h); a start or goal outside the grid or in a
// lethal cell is reported before any search.
[[nodiscard]] absl::StatusOr<PathReport> PlanPath(const Costmap& costmap,
                                                  const PathRequest& request,
                                                  PlannerWorkspace& workspace,
                                                  const CancelToken& cancel = {});

// Share of a polyline's length whose samples (every 0.05 m) lie in cells with `flag`.
[[nodiscard]] double FlagShare(const Costmap& costmap, const std::vector<WorldPoint>& pts,
                               Costmap::Flag flag);
// FlagShare with kOccupied.
[[nodiscard]] double OccupiedShare(const Costmap& costmap, const std::vector<WorldPoint>& pts);

}  // namespace digmap::plan
