// digmap.v1.SemanticMapService: fused fields, regions, and the rendered map.
#pragma once

#include "digmap/v1/semantic_map.grpc.pb.h"
#include "server/access.h"
#include "server/call_context.h"
#include "server/site_state.h"

namespace digmap::server {

// The request's fusion options, validated (INVALID_ARGUMENT naming the field).
[[nodiscard]] absl::StatusOr<FusionOverrides> FusionOverridesOf(const v1::FusionOptions& options);

// The site's map for `options` (SiteState::SemanticMap after FusionOverridesOf).
[[nodiscard]] absl::StatusOr<std::pair<std::shared_ptr<const SiteSnapshot>,
                                       std::shared_ptr<const fuse::SemanticMap>>>
MapFor(const SiteState& sites, std::int64_t site_id, const v1::FusionOptions& options,
       const CancelToken& cancel);

class SemanticMapService final : public v1::SemanticMapService::Service {
 public:
  SemanticMapService(SiteState& sites, CallWatcher& calls,
                     const AccessControl& access = AccessControl::Off())
      : sites_(sites), access_(access), calls_(calls) {}

  grpc::Status GetSemanticMap(grpc::ServerContext* context,
                              const v1::GetSemanticMapRequest* request,
                              v1::GetSemanticMapResponse* response) override;
  grpc::Status RenderMap(grpc::ServerContext* context, const v1::RenderMapRequest* request,
                         v1::RenderMapResponse* response) override;

 private:
  SiteState& sites_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
  CallWatcher& calls_;
};

}  // namespace digmap::server
