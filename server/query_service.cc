// QueryService: request conversion, the snapshot's costmap cache, the core site queries.
#include "server/query_service.h"

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/plan/costmap.h"
#include "core/sitemap/site_queries.h"
#include "server/convert.h"
#include "server/status_util.h"
#include "server/sync.h"

namespace digmap::server {
namespace {

v1::ParkingPlacement PlacementToProto(plan::ParkingPose::Placement p) {
  switch (p) {
    case plan::ParkingPose::Placement::kInsideArea: return v1::PARKING_PLACEMENT_INSIDE_AREA;
    case plan::ParkingPose::Placement::kCentreInArea: return v1::PARKING_PLACEMENT_CENTRE_IN_AREA;
    case plan::ParkingPose::Placement::kOutsideArea: return v1::PARKING_PLACEMENT_OUTSIDE_AREA;
  }
  return v1::PARKING_PLACEMENT_UNSPECIFIED;
}

// The snapshot with a fused map and a latest flight, or FAILED_PRECONDITION.
absl::StatusOr<std::shared_ptr<const SiteSnapshot>> ReadySite(const SiteState& sites,
                                                              std::int64_t site_id) {
  DIGMAP_ASSIGN_OR_RETURN(auto snap, sites.Get(site_id));
  if (!snap->latest || !snap->semantic) {
    return absl::FailedPreconditionError(
        absl::StrCat("site ", site_id, " has no processed flight yet: upload one first"));
  }
  return snap;
}

sitemap::SiteView ViewOf(const SiteSnapshot& snap) {
  return {&snap.site.grid, snap.site.entrance, snap.latest.get(), snap.semantic.get()};
}

// The request's vehicle profile: the explicit one, else the site's profile of that name
// (default "dump_truck"). INVALID_ARGUMENT / NOT_FOUND.
template <typename Request>
absl::StatusOr<VehicleProfile> VehicleOf(const SiteSnapshot& snap, const Request& request) {
  if (request.has_profile() && !request.profile().name().empty()) {
    return FromProto(request.profile());
  }
  const std::string wanted = request.vehicle().empty() ? "dump_truck" : request.vehicle();
  for (const auto& v : snap.site.vehicles) {
    if (v.name == wanted) return v;
  }
  return absl::NotFoundError(
      absl::StrCat("site ", snap.site.id, " has no vehicle profile '", wanted, "'"));
}

// The snapshot's costmap for `vehicle` (built once per snapshot and parameters).
absl::StatusOr<std::shared_ptr<const plan::Costmap>> CostmapFor(const SiteSnapshot& snap,
                                                                const VehicleProfile& vehicle,
                                                                double semantic_weight,
                                                                const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(
      const plan::CostmapParams params,
      sitemap::VehicleCostmapParams(vehicle.width_m, vehicle.margin_m, vehicle.max_slope_deg,
                                    semantic_weight));
  const std::string key = absl::StrCat(params.inflation_radius_m, "/", params.max_slope_deg, "/",
                                       params.semantic_weight);
  return snap.costmaps->GetOrBuild(
      key, [&]() -> absl::StatusOr<std::shared_ptr<const plan::Costmap>> {
        DIGMAP_ASSIGN_OR_RETURN(auto costmap,
                                sitemap::BuildSiteCostmap(ViewOf(snap), params, cancel));
        return std::make_shared<const plan::Costmap>(std::move(costmap));
      });
}

absl::StatusOr<std::optional<WorldPoint>> PointOf(bool has, const v1::Pose2D& pose,
                                                  const char* field) {
  if (!has) return std::optional<WorldPoint>();
  v1::WorldPoint w;
  w.set_x(pose.x());
  w.set_y(pose.y());
  DIGMAP_ASSIGN_OR_RETURN(const WorldPoint p, FromProto(w, field));
  return std::optional<WorldPoint>(p);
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
  MutexLock lock(&mu_);
  if (free_.empty()) return std::make_unique<plan::PlannerWorkspace>();
  auto ws = std::move(free_.back());
  free_.pop_back();
  return ws;
}

void QueryService::WorkspacePool::Release(std::unique_ptr<plan::PlannerWorkspace> ws) {
  MutexLock lock(&mu_);
  if (free_.size() < 8) free_.push_back(std::move(ws));
}

grpc::Status QueryService::SuggestParking(grpc::ServerContext* context,
                                          const v1::SuggestParkingRequest* request,
                                          v1::SuggestParkingResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  const CallWatcher::Watch call = calls_.Begin(context);
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(auto snap, ReadySite(sites_, request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(const VehicleProfile vehicle, VehicleOf(*snap, *request));
    if (request->k() < 0 || request->k() > 50) {
      return absl::InvalidArgumentError("k must be in [0, 50] (0 = 3)");
    }
    sitemap::ParkingQuery query;
    query.vehicle = {vehicle.object_class, vehicle.length_m, vehicle.width_m, vehicle.margin_m};
    DIGMAP_ASSIGN_OR_RETURN(query.start, PointOf(request->has_start(), request->start(), "start"));
    if (request->has_target()) {
      DIGMAP_ASSIGN_OR_RETURN(query.target, FromProto(request->target(), "target"));
    }
    query.max_results = request->k() == 0 ? 3 : request->k();
    query.with_path = request->with_path();
    DIGMAP_ASSIGN_OR_RETURN(auto costmap, CostmapFor(*snap, vehicle, 0.0, call.token()));
    auto ws = workspaces_.Acquire();
    auto answer = sitemap::SuggestParking(ViewOf(*snap), *costmap, query, *ws, call.token());
    workspaces_.Release(std::move(ws));
    if (!answer.ok()) return answer.status();
    response->set_reason(answer->result.explanation);
    for (const auto& p : answer->result.poses) {
      auto* s = response->add_suggestions();
      s->mutable_pose()->set_x(p.position.x);
      s->mutable_pose()->set_y(p.position.y);
      s->mutable_pose()->set_yaw(p.yaw);
      s->set_score(p.score);
      s->set_potential(p.mean_potential);
      s->set_distance_to_target_m(p.distance_to_target_m);
      s->set_reason(p.reasons);
      s->set_placement(PlacementToProto(p.placement));
      s->set_distance_to_area_m(p.distance_to_area_m);
    }
    if (answer->path) FillPath(*answer->path, response->mutable_path());
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status QueryService::PlanPath(grpc::ServerContext* context,
                                    const v1::PlanPathRequest* request,
                                    v1::PlanPathResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  const CallWatcher::Watch call = calls_.Begin(context);
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(auto snap, ReadySite(sites_, request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(const VehicleProfile vehicle, VehicleOf(*snap, *request));
    if (!request->has_goal()) return absl::InvalidArgumentError("goal is required");
    sitemap::PathQuery query;
    DIGMAP_ASSIGN_OR_RETURN(auto goal, PointOf(true, request->goal(), "goal"));
    query.goal = *goal;
    DIGMAP_ASSIGN_OR_RETURN(query.start, PointOf(request->has_start(), request->start(), "start"));
    query.compare_obstacle_only = request->compare_obstacle_only();
    DIGMAP_ASSIGN_OR_RETURN(
        auto costmap, CostmapFor(*snap, vehicle, request->semantic_weight(), call.token()));
    auto ws = workspaces_.Acquire();
    auto report = sitemap::PlanPath(ViewOf(*snap), *costmap, query, *ws, call.token());
    workspaces_.Release(std::move(ws));
    if (!report.ok()) return report.status();
    FillPath(report->semantic, response->mutable_path());
    if (report->obstacle_only) FillPath(*report->obstacle_only, response->mutable_obstacle_only());
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

}  // namespace digmap::server
