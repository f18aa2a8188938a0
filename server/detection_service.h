// digmap.v1.DetectionService: detections of a flight, operator labels, and training the
// site's classifier from them.
#pragma once

#include <functional>
#include <mutex>

#include "digmap/v1/detection.grpc.pb.h"
#include "server/model_provider.h"
#include "server/pipeline_processor.h"
#include "server/site_registry.h"
#include "server/store/store.h"

namespace digmap::server {

class DetectionService final : public v1::DetectionService::Service {
 public:
  DetectionService(Store& store, SiteRegistry& registry, ModelProvider& models,
                   PipelineOptions options)
      : store_(store), registry_(registry), models_(models), options_(std::move(options)) {}

  grpc::Status ListDetections(grpc::ServerContext* context,
                              const v1::ListDetectionsRequest* request,
                              v1::ListDetectionsResponse* response) override;
  grpc::Status LabelDetections(grpc::ServerContext* context,
                               const v1::LabelDetectionsRequest* request,
                               v1::LabelDetectionsResponse* response) override;
  // Train on all labelled flights but the newest, validate (class weights, evaluation) on
  // the newest. Unlabelled detections of a labelled flight count as confirmed.
  grpc::Status TrainClassifier(grpc::ServerContext* context,
                               const v1::TrainClassifierRequest* request,
                               v1::ModelInfo* response) override;
  grpc::Status GetModelInfo(grpc::ServerContext* context, const v1::GetModelInfoRequest* request,
                            v1::ModelInfo* response) override;

 private:
  Store& store_;
  SiteRegistry& registry_;
  ModelProvider& models_;
  PipelineOptions options_;
  std::mutex train_mu_;  // one training at a time
};

}  // namespace digmap::server
