// SiteQueries: request conversion, the snapshot's costmap cache, the core site queries.
#include "server/site_queries.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "server/convert.h"
#include "server/sync.h"

namespace digmap::server {
namespace {

// The request's vehicle profile: the explicit one, else the site's profile of that name.
template <typename Request>
absl::StatusOr<VehicleProfile> VehicleOf(const SiteSnapshot& snap, const Request& request) {
  if (request.has_profile() && !request.profile().name().empty()) {
    return FromProto(request.profile());
  }
  return SiteQueries::Vehicle(snap, request.vehicle());
}

absl::StatusOr<std::optional<WorldPoint>> PointOf(bool has, const v1::Pose2D& pose,
                                                  const char* field) {
  if (!has) return std::optional<WorldPoint>();
  // The heading is not used for the point but a NaN one is a client bug all the same (it was
  // served as "start cell is an obstacle").
  if (!std::isfinite(pose.yaw())) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": yaw must be finite"));
  }
  v1::WorldPoint w;
  w.set_x(pose.x());
  w.set_y(pose.y());
  DIGMAP_ASSIGN_OR_RETURN(const WorldPoint p, FromProto(w, field));
  return std::optional<WorldPoint>(p);
}

}  // namespace

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteQueries::ReadySite(
    std::int64_t site_id) const {
  DIGMAP_ASSIGN_OR_RETURN(auto snap, sites_.Get(site_id));
  if (!snap->latest || !snap->semantic) {
    return absl::FailedPreconditionError(
        absl::StrCat("site ", site_id, " has no processed flight yet: upload one first"));
  }
  return snap;
}

absl::StatusOr<VehicleProfile> SiteQueries::Vehicle(const SiteSnapshot& snap,
                                                    const std::string& name) {
  const std::string wanted = name.empty() ? "dump_truck" : name;
  for (const auto& v : snap.site.vehicles) {
    if (v.name == wanted) return v;
  }
  return absl::NotFoundError(
      absl::StrCat("site ", snap.site.id, " has no vehicle profile '", wanted, "'"));
}

absl::StatusOr<std::shared_ptr<const plan::Costmap>> SiteQueries::Costmap(
    const SiteSnapshot& snap, const VehicleProfile& vehicle, double semantic_weight,
    const CancelToken& cancel, const MemoryGuard* memory) {
  DIGMAP_ASSIGN_OR_RETURN(
      const plan::CostmapParams params,
      sitemap::VehicleCostmapParams(vehicle.width_m, vehicle.margin_m, vehicle.max_slope_deg,
                                    semantic_weight));
  const std::string key = absl::StrCat(params.inflation_radius_m, "/", params.max_slope_deg, "/",
                                       params.semantic_weight);
  return snap.costmaps->GetOrBuild(
      key, [&]() -> absl::StatusOr<std::shared_ptr<const plan::Costmap>> {
        DIGMAP_RETURN_IF_ERROR(Admit(memory, "a query that needs a new costmap"));
        DIGMAP_ASSIGN_OR_RETURN(auto costmap,
                                sitemap::BuildSiteCostmap(ViewOf(snap), params, cancel));
        return std::make_shared<const plan::Costmap>(std::move(costmap));
      });
}

absl::StatusOr<ParkingReply> SiteQueries::SuggestParking(const v1::SuggestParkingRequest& request,
                                                         const CancelToken& cancel) {
  ParkingReply reply;
  DIGMAP_ASSIGN_OR_RETURN(reply.snapshot, ReadySite(request.site_id()));
  const SiteSnapshot& snap = *reply.snapshot;
  DIGMAP_ASSIGN_OR_RETURN(reply.vehicle, VehicleOf(snap, request));
  if (request.k() < 0 || request.k() > 50) {
    return absl::InvalidArgumentError("k must be in [0, 50] (0 = 3)");
  }
  sitemap::ParkingQuery query;
  const VehicleProfile& v = reply.vehicle;
  query.vehicle = {v.object_class, v.length_m, v.width_m, v.margin_m};
  DIGMAP_ASSIGN_OR_RETURN(query.start, PointOf(request.has_start(), request.start(), "start"));
  if (request.has_target()) {
    DIGMAP_ASSIGN_OR_RETURN(query.target, FromProto(request.target(), "target"));
  }
  query.max_results = request.k() == 0 ? 3 : request.k();
  query.with_path = request.with_path();
  DIGMAP_ASSIGN_OR_RETURN(auto costmap, Costmap(snap, v, 0.0, cancel, memory_));
  auto ws = workspaces_.Acquire();
  auto answer = sitemap::SuggestParking(ViewOf(snap), *costmap, query, *ws, cancel);
  workspaces_.Release(std::move(ws));
  if (!answer.ok()) return answer.status();
  reply.answer = *std::move(answer);
  return reply;
}

absl::StatusOr<PathReply> SiteQueries::PlanPath(const v1::PlanPathRequest& request,
                                                const CancelToken& cancel) {
  PathReply reply;
  DIGMAP_ASSIGN_OR_RETURN(reply.snapshot, ReadySite(request.site_id()));
  const SiteSnapshot& snap = *reply.snapshot;
  DIGMAP_ASSIGN_OR_RETURN(const VehicleProfile vehicle, VehicleOf(snap, request));
  if (!request.has_goal()) return absl::InvalidArgumentError("goal is required");
  sitemap::PathQuery query;
  DIGMAP_ASSIGN_OR_RETURN(auto goal, PointOf(true, request.goal(), "goal"));
  query.goal = *goal;
  DIGMAP_ASSIGN_OR_RETURN(query.start, PointOf(request.has_start(), request.start(), "start"));
  query.compare_obstacle_only = request.compare_obstacle_only();
  DIGMAP_ASSIGN_OR_RETURN(auto costmap,
                          Costmap(snap, vehicle, request.semantic_weight(), cancel, memory_));
  auto ws = workspaces_.Acquire();
  auto report = sitemap::PlanPath(ViewOf(snap), *costmap, query, *ws, cancel);
  workspaces_.Release(std::move(ws));
  if (!report.ok()) return report.status();
  reply.report = *std::move(report);
  return reply;
}

std::unique_ptr<plan::PlannerWorkspace> SiteQueries::WorkspacePool::Acquire() {
  MutexLock lock(&mu_);
  if (free_.empty()) return std::make_unique<plan::PlannerWorkspace>();
  auto ws = std::move(free_.back());
  free_.pop_back();
  return ws;
}

void SiteQueries::WorkspacePool::Release(std::unique_ptr<plan::PlannerWorkspace> ws) {
  MutexLock lock(&mu_);
  if (free_.size() < 8) free_.push_back(std::move(ws));
}

}  // namespace digmap::server
