// digmap.v1.DetectionService: detections of a flight, operator labels, and training the
// site's classifier from them.
#pragma once

#include "digmap/v1/detection.grpc.pb.h"
#include "server/access.h"
#include "server/call_context.h"
#include "server/site_state.h"

namespace digmap::server {

class DetectionService final : public v1::DetectionService::Service {
 public:
  DetectionService(SiteState& sites, CallWatcher& calls,
                   const AccessControl& access = AccessControl::Off())
      : sites_(sites), access_(access), calls_(calls) {}

  grpc::Status ListDetections(grpc::ServerContext* context,
                              const v1::ListDetectionsRequest* request,
                              v1::ListDetectionsResponse* response) override;
  grpc::Status LabelDetections(grpc::ServerContext* context,
                               const v1::LabelDetectionsRequest* request,
                               v1::LabelDetectionsResponse* response) override;
  // SiteState::TrainClassifier (pipeline::TrainSiteClassifier's protocol).
  grpc::Status TrainClassifier(grpc::ServerContext* context,
                               const v1::TrainClassifierRequest* request,
                               v1::ModelInfo* response) override;
  grpc::Status GetModelInfo(grpc::ServerContext* context, const v1::GetModelInfoRequest* request,
                            v1::ModelInfo* response) override;

 private:
  SiteState& sites_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
  CallWatcher& calls_;
};

}  // namespace digmap::server
