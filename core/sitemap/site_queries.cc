// Site queries.
#include "core/sitemap/site_queries.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/plan/snap.h"

namespace digmap::sitemap {
namespace {

absl::Status InsideSite(const SiteGrid& grid, WorldPoint p, const char* what) {
  if (grid.Contains(p)) return absl::OkStatus();
  return absl::OutOfRangeError(absl::StrCat(what, " (", p.x, ", ", p.y, ") is outside the site"));
}

}  // namespace

absl::StatusOr<plan::Costmap> BuildSiteCostmap(const SiteView& site,
                                               const plan::CostmapParams& params,
                                               const CancelToken& cancel) {
  return plan::Costmap::Build(*site.grid, ObstacleInputsOf(*site.latest), site.semantic, params,
                              cancel);
}

absl::StatusOr<WorldPoint> QueryStart(const SiteView& site, const plan::Costmap& costmap,
                                      const std::optional<WorldPoint>& start) {
  if (start) {
    DIGMAP_RETURN_IF_ERROR(InsideSite(*site.grid, *start, "start"));
    return *start;
  }
  return plan::SnapToFree(costmap, site.entrance, kEntranceSnapRadiusM);
}

absl::StatusOr<ParkingAnswer> SuggestParking(const SiteView& site, const plan::Costmap& costmap,
                                             const ParkingQuery& query,
                                             plan::PlannerWorkspace& workspace,
                                             const CancelToken& cancel) {
  ParkingAnswer out;
  DIGMAP_ASSIGN_OR_RETURN(out.start, QueryStart(site, costmap, query.start));
  plan::ParkingRequest req;
  req.vehicle = query.vehicle;
  req.start = out.start;
  req.max_results = query.max_results;
  if (query.target) {
    DIGMAP_RETURN_IF_ERROR(InsideSite(*site.grid, *query.target, "target"));
    req.target = query.target;
  }
  DIGMAP_ASSIGN_OR_RETURN(out.result, plan::SuggestParking(costmap, *site.semantic, req, cancel));
  if (out.result.outcome == plan::ParkingOutcome::kStartBlocked) {
    return absl::FailedPreconditionError(out.result.explanation);
  }
  if (query.with_path && !out.result.poses.empty()) {
    plan::PathRequest path;
    path.start = out.start;
    path.goal = out.result.poses.front().position;
    path.compare_obstacle_only = false;
    DIGMAP_ASSIGN_OR_RETURN(auto report, plan::PlanPath(costmap, path, workspace, cancel));
    out.path = std::move(report.semantic);
  }
  return out;
}

absl::StatusOr<plan::PathReport> PlanPath(const SiteView& site, const plan::Costmap& costmap,
                                          const PathQuery& query,
                                          plan::PlannerWorkspace& workspace,
                                          const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(InsideSite(*site.grid, query.goal, "goal"));
  DIGMAP_ASSIGN_OR_RETURN(const WorldPoint start, QueryStart(site, costmap, query.start));
  plan::PathRequest req;
  req.start = start;
  req.goal = query.goal;
  req.compare_obstacle_only = query.compare_obstacle_only;
  return plan::PlanPath(costmap, req, workspace, cancel);
}

bool DetectionFilter::Matches(const Detection& d) const {
  if (!classes.empty() &&
      std::find(classes.begin(), classes.end(), d.object_class) == classes.end()) {
    return false;
  }
  if (d.confidence < min_confidence) return false;
  return area.empty() || PolygonContains(area, d.box.center);
}

}  // namespace digmap::sitemap
