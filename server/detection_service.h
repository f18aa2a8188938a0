// digmap.v1.DetectionService: detections of a flight, operator labels, training the site's
// classifier from them, and the lifecycle of the site's models.
#pragma once

#include "digmap/v1/detection.grpc.pb.h"
#include "server/access.h"
#include "server/call_context.h"
#include "server/memory_guard.h"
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
  // SiteState::LabelArea; the area as a polygon or an oriented box (its corners).
  grpc::Status LabelArea(grpc::ServerContext* context, const v1::LabelAreaRequest* request,
                         v1::AreaLabel* response) override;
  // What to label next: pipeline::RankForLabelling over a flight's or a site's stored
  // detections and labels.
  grpc::Status RankForLabelling(grpc::ServerContext* context,
                                const v1::RankForLabellingRequest* request,
                                v1::RankForLabellingResponse* response) override;
  // SiteState::TrainClassifier (pipeline::TrainSiteClassifier's protocol).
  grpc::Status TrainClassifier(grpc::ServerContext* context,
                               const v1::TrainClassifierRequest* request,
                               v1::ModelInfo* response) override;
  grpc::Status GetModelInfo(grpc::ServerContext* context, const v1::GetModelInfoRequest* request,
                            v1::ModelInfo* response) override;
  // The model lifecycle (docs/models.md): SiteState's ListModels, ActivateModel,
  // ExportModel, ImportModel and the re-classification job they start.
  grpc::Status ListModels(grpc::ServerContext* context, const v1::ListModelsRequest* request,
                          v1::ListModelsResponse* response) override;
  grpc::Status ActivateModel(grpc::ServerContext* context,
                             const v1::ActivateModelRequest* request,
                             v1::ModelInfo* response) override;
  grpc::Status ExportModel(grpc::ServerContext* context, const v1::ExportModelRequest* request,
                           v1::ExportedModel* response) override;
  grpc::Status ImportModel(grpc::ServerContext* context, const v1::ImportModelRequest* request,
                           v1::ModelInfo* response) override;
  grpc::Status GetReclassification(grpc::ServerContext* context,
                                   const v1::GetReclassificationRequest* request,
                                   v1::Reclassification* response) override;

  // Admission by memory for the expensive calls (server/memory_guard.h); none: no check.
  void set_memory_guard(const MemoryGuard* memory) { memory_ = memory; }

 private:
  SiteState& sites_;
  const AccessControl& access_;  // every handler asks it first (server/access.h)
  const MemoryGuard* memory_ = nullptr;
  CallWatcher& calls_;
};

}  // namespace digmap::server
