// QueryService: vehicle profile resolution, costmap cache, core planner calls.
#include "server/query_service.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/grid/region.h"
#include "core/pipeline/surface_training.h"
#include "core/plan/costmap.h"
#include "core/plan/parking.h"
#include "core/plan/path_planner.h"
#include "server/call_context.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

// The snapshot with a fused map and a latest flight, or FAILED_PRECONDITION.
absl::StatusOr<std::shared_ptr<const SiteSnapshot>> ReadySite(const SiteRegistry& registry,
                                                              std::int64_t site_id) {
  DIGMAP_ASSIGN_OR_RETURN(auto snap, FindSite(registry, site_id));
  if (!snap->latest || !snap->semantic) {
    return absl::FailedPreconditionError(
        absl::StrCat("site ", site_id, " has no processed flight yet: upload one first"));
  }
  return snap;
}

// The named profile of the site, or the explicit one; INVALID_ARGUMENT / NOT_FOUND.
absl::StatusOr<VehicleProfile> ResolveVehicle(const SiteSnapshot& snap, const std::string& name,
                                              const v1::VehicleProfile* explicit_profile) {
  if (explicit_profile && !explicit_profile->name().empty()) return FromProto(*explicit_profile);
  const std::string wanted = name.empty() ? "dump_truck" : name;
  for (const auto& v : snap.site.vehicles) {
    if (v.name == wanted) return v;
  }
  return absl::NotFoundError(
      absl::StrCat("site ", snap.site.id, " has no vehicle profile '", wanted, "'"));
}

// `semantic_weight`: 0 = the core default, < 0 = obstacles only.
absl::StatusOr<std::shared_ptr<const plan::Costmap>> CostmapFor(const SiteSnapshot& snap,
                                                                const VehicleProfile& v,
                                                                double semantic_weight,
                                                                const CancelToken& cancel) {
  plan::CostmapParams params;
  params.inflation_radius_m = 0.5 * v.width_m + v.margin_m;
  params.max_slope_deg = v.max_slope_deg;
  if (semantic_weight < 0) {
    params.semantic_weight = 0.0;
  } else if (semantic_weight > 0) {
    params.semantic_weight = semantic_weight;
  }
  if (!std::isfinite(semantic_weight) || params.semantic_weight > 1000) {
    return absl::InvalidArgumentError("semantic_weight must be finite and at most 1000");
  }
  const std::string key = absl::StrCat(params.inflation_radius_m, "/", params.max_slope_deg, "/",
                                       params.semantic_weight);
  return snap.costmaps->GetOrBuild(
      key, [&]() -> absl::StatusOr<std::shared_ptr<const plan::Costmap>> {
        plan::ObstacleInputs inputs;
        inputs.objects = &snap.latest->height_above_ground;
        inputs.object_threshold = 0.5f;
        inputs.slope_deg = &snap.latest->slope_deg;
        if (!snap.latest->surface.empty()) {
          inputs.surface = &snap.latest->surface;
          inputs.road_class = static_cast<float>(pipeline::kRoadSurface);
        }
        DIGMAP_ASSIGN_OR_RETURN(
            auto costmap,
            plan::Costmap::Build(snap.site.grid, inputs, snap.semantic.get(), params, cancel));
        return std::make_shared<const plan::Costmap>(std::move(costmap));
      });
}

absl::StatusOr<WorldPoint> PointIn(const SiteSnapshot& snap, const v1::Pose2D& pose,
                                   const char* field) {
  DIGMAP_ASSIGN_OR_RETURN(const WorldPoint p, FromProto(
                                                  [&] {
                                                    v1::WorldPoint w;
                                                    w.set_x(pose.x());
                                                    w.set_y(pose.y());
                                                    return w;
                                                  }(),
                                                  field));
  if (!snap.site.grid.Contains(p)) {
    return absl::OutOfRangeError(
        absl::StrCat(field, " (", p.x, ", ", p.y, ") is outside site ", snap.site.id));
  }
  return p;
}

// The site entrance usually lies on the site edge, inside the inflated border: the default
// start is the nearest free cell within `radius_m` of it. Explicit starts are not moved.
WorldPoint SnapToFree(const plan::Costmap& costmap, WorldPoint p, double radius_m) {
  const SiteGrid& g = costmap.grid();
  auto cell = g.CellAt(p);
  if (cell && !costmap.IsLethal(*cell)) return p;
  double best = std::numeric_limits<double>::infinity();
  WorldPoint out = p;
  ForEachCellInCircle(g, p, radius_m, [&](CellIndex c) {
    if (costmap.IsLethal(c)) return;
    const WorldPoint q = g.CellCenter(c);
    const double d = std::hypot(q.x - p.x, q.y - p.y);
    if (d < best) {
      best = d;
      out = q;
    }
  });
  return out;
}

// The request's start, or the free cell nearest the site entrance.
absl::StatusOr<WorldPoint> StartOf(const SiteSnapshot& snap, const plan::Costmap& costmap,
                                   const v1::Pose2D* start) {
  if (start) return PointIn(snap, *start, "start");
  return SnapToFree(costmap, snap.site.entrance, 15.0);
}

// The request's vehicle profile (by name, or the explicit one).
template <typename Request>
absl::StatusOr<VehicleProfile> VehicleOf(const SiteSnapshot& snap, const Request& request) {
  return ResolveVehicle(snap, request.vehicle(),
                        request.has_profile() ? &request.profile() : nullptr);
}

void FillPath(const plan::PlannedPath& p, v1::PathResult* out) {
  for (const auto& w : p.waypoints) *out->add_points() = ToProto(w);
  out->set_length_m(p.smoothed_length_m);
  out->set_cost(p.cost);
  out->set_occupied_share(p.smoothed_occupied_share);
  out->set_road_share(p.smoothed_road_share);
  out->set_expansions(p.expansions);
  out->set_plan_ms(p.search_ms);
}

}  // namespace

std::unique_ptr<plan::PlannerWorkspace> QueryService::WorkspacePool::Acquire() {
  std::lock_guard lock(mu_);
  if (free_.empty()) return std::make_unique<plan::PlannerWorkspace>();
  auto ws = std::move(free_.back());
  free_.pop_back();
  return ws;
}

void QueryService::WorkspacePool::Release(std::unique_ptr<plan::PlannerWorkspace> ws) {
  std::lock_guard lock(mu_);
  if (free_.size() < 8) free_.push_back(std::move(ws));
}

grpc::Status QueryService::SuggestParking(grpc::ServerContext* context,
                                          const v1::SuggestParkingRequest* request,
                                          v1::SuggestParkingResponse* response) {
  auto run = [&]() -> absl::Status {
    const CancelToken cancel = TokenFor(context);
    DIGMAP_ASSIGN_OR_RETURN(auto snap, ReadySite(registry_, request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(const VehicleProfile vehicle, VehicleOf(*snap, *request));
    if (request->k() < 0 || request->k() > 50) {
      return absl::InvalidArgumentError("k must be in [0, 50] (0 = 3)");
    }
    DIGMAP_ASSIGN_OR_RETURN(auto costmap, CostmapFor(*snap, vehicle, 0.0, cancel));
    DIGMAP_ASSIGN_OR_RETURN(
        const WorldPoint start,
        StartOf(*snap, *costmap, request->has_start() ? &request->start() : nullptr));
    plan::ParkingRequest req;
    req.vehicle = {vehicle.object_class, vehicle.length_m, vehicle.width_m, vehicle.margin_m};
    req.start = start;
    req.max_results = request->k() == 0 ? 3 : request->k();
    if (request->has_target()) {
      DIGMAP_ASSIGN_OR_RETURN(const WorldPoint t, FromProto(request->target(), "target"));
      if (!snap->site.grid.Contains(t)) return absl::OutOfRangeError("target is outside the site");
      req.target = t;
    }
    DIGMAP_ASSIGN_OR_RETURN(auto result,
                            plan::SuggestParking(*costmap, *snap->semantic, req, cancel));
    response->set_reason(result.explanation);
    if (result.outcome == plan::ParkingOutcome::kStartBlocked) {
      return absl::FailedPreconditionError(result.explanation);
    }
    for (const auto& p : result.poses) {
      auto* s = response->add_suggestions();
      s->mutable_pose()->set_x(p.position.x);
      s->mutable_pose()->set_y(p.position.y);
      s->mutable_pose()->set_yaw(p.yaw);
      s->set_score(p.score);
      s->set_potential(p.mean_potential);
      s->set_distance_to_target_m(p.distance_to_target_m);
      s->set_reason(p.reasons);
    }
    if (request->with_path() && !result.poses.empty()) {
      auto ws = workspaces_.Acquire();
      plan::PathRequest path_req;
      path_req.start = start;
      path_req.goal = result.poses.front().position;
      path_req.compare_obstacle_only = false;
      auto report = plan::PlanPath(*costmap, path_req, *ws, cancel);
      workspaces_.Release(std::move(ws));
      if (!report.ok()) return report.status();
      FillPath(report->semantic, response->mutable_path());
    }
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status QueryService::PlanPath(grpc::ServerContext* context,
                                    const v1::PlanPathRequest* request,
                                    v1::PlanPathResponse* response) {
  auto run = [&]() -> absl::Status {
    const CancelToken cancel = TokenFor(context);
    DIGMAP_ASSIGN_OR_RETURN(auto snap, ReadySite(registry_, request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(const VehicleProfile vehicle, VehicleOf(*snap, *request));
    if (!request->has_goal()) return absl::InvalidArgumentError("goal is required");
    DIGMAP_ASSIGN_OR_RETURN(const WorldPoint goal, PointIn(*snap, request->goal(), "goal"));
    DIGMAP_ASSIGN_OR_RETURN(auto costmap,
                            CostmapFor(*snap, vehicle, request->semantic_weight(), cancel));
    DIGMAP_ASSIGN_OR_RETURN(
        const WorldPoint start,
        StartOf(*snap, *costmap, request->has_start() ? &request->start() : nullptr));
    plan::PathRequest req;
    req.start = start;
    req.goal = goal;
    req.compare_obstacle_only = request->compare_obstacle_only();
    auto ws = workspaces_.Acquire();
    auto report = plan::PlanPath(*costmap, req, *ws, cancel);
    workspaces_.Release(std::move(ws));
    if (!report.ok()) return report.status();
    FillPath(report->semantic, response->mutable_path());
    if (report->obstacle_only) FillPath(*report->obstacle_only, response->mutable_obstacle_only());
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

}  // namespace digmap::server
