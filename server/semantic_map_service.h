// digmap.v1.SemanticMapService: fused fields, regions, and the rendered map.
#pragma once

#include "digmap/v1/semantic_map.grpc.pb.h"
#include "server/site_models.h"
#include "server/site_registry.h"
#include "server/store/store.h"

namespace digmap::server {

class SemanticMapService final : public v1::SemanticMapService::Service {
 public:
  SemanticMapService(Store& store, SiteRegistry& registry, const SiteModelParams& params)
      : store_(store), registry_(registry), params_(params) {}

  grpc::Status GetSemanticMap(grpc::ServerContext* context,
                              const v1::GetSemanticMapRequest* request,
                              v1::GetSemanticMapResponse* response) override;
  grpc::Status RenderMap(grpc::ServerContext* context, const v1::RenderMapRequest* request,
                         v1::RenderMapResponse* response) override;

 private:
  // The snapshot's semantic map for default options, else one fused anew from the stored
  // detections with the requested window / half-life / threshold.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const fuse::SemanticMap>> MapFor(
      const SiteSnapshot& snap, const v1::FusionOptions& options, const CancelToken& cancel);

  Store& store_;
  SiteRegistry& registry_;
  SiteModelParams params_;
};

}  // namespace digmap::server
