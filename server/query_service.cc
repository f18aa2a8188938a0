// QueryService: SiteQueries' answers as responses.
#include "server/query_service.h"

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "server/convert.h"
#include "server/status_util.h"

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

grpc::Status QueryService::SuggestParking(grpc::ServerContext* context,
                                          const v1::SuggestParkingRequest* request,
                                          v1::SuggestParkingResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  const CallWatcher::Watch call = calls_.Begin(context);
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(const ParkingReply reply,
                            queries_.SuggestParking(*request, call.token()));
    const sitemap::ParkingAnswer* answer = &reply.answer;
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
    DIGMAP_ASSIGN_OR_RETURN(const PathReply reply, queries_.PlanPath(*request, call.token()));
    const plan::PathReport* report = &reply.report;
    FillPath(report->semantic, response->mutable_path());
    if (report->obstacle_only) FillPath(*report->obstacle_only, response->mutable_obstacle_only());
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

}  // namespace digmap::server
