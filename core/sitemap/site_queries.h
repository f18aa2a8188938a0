// The queries of a site's vehicles on its published maps: parking suggestions (with the
// path to the best one) and paths, from the site entrance unless a start is given.
#pragma once

#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/common/object_class.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/geometry.h"
#include "core/objects/detection.h"
#include "core/plan/costmap.h"
#include "core/plan/parking.h"
#include "core/plan/path_planner.h"
#include "core/sitemap/latest_flight.h"

namespace digmap::sitemap {

// A start left unset is the free cell nearest the site entrance within this [m].
inline constexpr double kEntranceSnapRadiusM = 15.0;

// What a query reads of a site. Pointers must outlive the call.
struct SiteView {
  const SiteGrid* grid = nullptr;
  WorldPoint entrance;
  const LatestFlight* latest = nullptr;
  const fuse::SemanticMap* semantic = nullptr;
};

// A costmap of the site for a vehicle (BuildCostmap of the latest flight's obstacles and the
// semantic map). Errors of plan::Costmap::Build.
[[nodiscard]] absl::StatusOr<plan::Costmap> BuildSiteCostmap(const SiteView& site,
                                                             const plan::CostmapParams& params,
                                                             const CancelToken& cancel = {});

// The start of a query: `start` as given (OUT_OF_RANGE when it lies outside the site; it is
// not moved), else the entrance snapped to the nearest free cell (plan::SnapToFree within
// kEntranceSnapRadiusM).
[[nodiscard]] absl::StatusOr<WorldPoint> QueryStart(const SiteView& site,
                                                    const plan::Costmap& costmap,
                                                    const std::optional<WorldPoint>& start);

struct ParkingQuery {
  plan::VehicleSpec vehicle;
  std::optional<WorldPoint> start;   // unset: the entrance (QueryStart)
  std::optional<WorldPoint> target;  // OUT_OF_RANGE when outside the site
  int max_results = 3;
  bool with_path = false;  // also the semantic path to the best pose
};

struct ParkingAnswer {
  WorldPoint start;
  plan::ParkingResult result;
  std::optional<plan::PlannedPath> path;  // with_path and a pose found
};

// plan::SuggestParking from the query's start, and the path to the best pose.
// FAILED_PRECONDITION when the start is blocked (with the parking explanation); errors of
// the planners; CANCELLED / DEADLINE_EXCEEDED.
[[nodiscard]] absl::StatusOr<ParkingAnswer> SuggestParking(const SiteView& site,
                                                           const plan::Costmap& costmap,
                                                           const ParkingQuery& query,
                                                           plan::PlannerWorkspace& workspace,
                                                           const CancelToken& cancel = {});

struct PathQuery {
  std::optional<WorldPoint> start;  // unset: the entrance (QueryStart)
  WorldPoint goal;                  // OUT_OF_RANGE when outside the site
  bool compare_obstacle_only = false;
};

// plan::PlanPath from the query's start to its goal. Errors as SuggestParking's.
[[nodiscard]] absl::StatusOr<plan::PathReport> PlanPath(const SiteView& site,
                                                        const plan::Costmap& costmap,
                                                        const PathQuery& query,
                                                        plan::PlannerWorkspace& workspace,
                                                        const CancelToken& cancel = {});

// Which detections a listing returns: of `classes` (empty: all), at least `min_confidence`
// likely, with the box centre inside `area` (empty: anywhere).
struct DetectionFilter {
  std::vector<ObjectClass> classes;
  float min_confidence = 0.0f;
  Polygon area;

  [[nodiscard]] bool Matches(const Detection& d) const;
};

}  // namespace digmap::sitemap
