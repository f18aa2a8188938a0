// DetectionService: request conversion and SiteState calls.
#include "server/detection_service.h"

#include <cmath>
#include <map>

#include "core/common/status_macros.h"
#include "core/sitemap/site_queries.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

void FillModelInfo(const ActiveModel& active, v1::ModelInfo* out) {
  out->set_model_id(active.record.id);
  out->set_site_id(active.record.site_id);
  out->set_description(active.record.description);
  out->set_created_unix(active.record.created_unix);
  out->set_feature_version(classify::kFeatureVersion);
}

}  // namespace

grpc::Status DetectionService::ListDetections(grpc::ServerContext* context,
                                              const v1::ListDetectionsRequest* request,
                                              v1::ListDetectionsResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto run = [&]() -> absl::Status {
    sitemap::DetectionFilter filter;
    for (int c : request->classes()) {
      DIGMAP_ASSIGN_OR_RETURN(const ObjectClass cls,
                              FromProto(static_cast<v1::ObjectClass>(c), "classes"));
      filter.classes.push_back(cls);
    }
    DIGMAP_ASSIGN_OR_RETURN(filter.area, FromProto(request->area(), "area"));
    if (!std::isfinite(request->min_confidence())) {
      return absl::InvalidArgumentError("min_confidence must be finite");
    }
    filter.min_confidence = request->min_confidence();
    DIGMAP_ASSIGN_OR_RETURN(const FlightDetections found, sites_.Detections(request->flight_id()));
    const std::map<std::int64_t, ObjectClass> label_of(found.labels.begin(), found.labels.end());
    for (const auto& d : found.detections) {
      if (!filter.Matches(d)) continue;
      auto* out = response->add_detections();
      *out = ToProto(d, found.site->site.grid, found.flight.id);
      if (auto it = label_of.find(d.id); it != label_of.end()) out->set_label(ToProto(it->second));
    }
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status DetectionService::LabelDetections(grpc::ServerContext* context,
                                               const v1::LabelDetectionsRequest* request,
                                               v1::LabelDetectionsResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto run = [&]() -> absl::Status {
    if (request->labels().empty()) return absl::InvalidArgumentError("no labels given");
    std::vector<std::pair<std::int64_t, ObjectClass>> labels;
    for (const auto& l : request->labels()) {
      DIGMAP_ASSIGN_OR_RETURN(const ObjectClass cls,
                              FromProto(l.object_class(), "labels.object_class"));
      labels.emplace_back(l.detection_id(), cls);
    }
    DIGMAP_RETURN_IF_ERROR(sites_.LabelDetections(request->flight_id(), labels));
    response->set_labelled(static_cast<int>(labels.size()));
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status DetectionService::TrainClassifier(grpc::ServerContext* context,
                                               const v1::TrainClassifierRequest* request,
                                               v1::ModelInfo* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  const CallWatcher::Watch call = calls_.Begin(context);
  const std::vector<std::int64_t> flight_ids(request->flight_ids().begin(),
                                             request->flight_ids().end());
  auto trained = sites_.TrainClassifier(request->site_id(), flight_ids, call.token());
  if (!trained.ok()) return ToGrpc(trained.status());
  FillModelInfo(trained->model, response);
  const auto iou = trained->counts.Iou();
  for (ObjectClass c : kAllObjectClasses) {
    const int i = ToIndex(c);
    auto* s = response->add_evaluation();
    s->set_object_class(ToProto(c));
    s->set_iou(std::isnan(iou[i]) ? 0.0 : iou[i]);
    s->set_support(static_cast<int>(trained->counts.tp[i] + trained->counts.fn[i]));
  }
  response->set_mean_iou(trained->counts.MeanIou());
  return grpc::Status::OK;
}

grpc::Status DetectionService::GetModelInfo(grpc::ServerContext* context,
                                            const v1::GetModelInfoRequest* request,
                                            v1::ModelInfo* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto active = sites_.Classifier(request->site_id());
  if (!active.ok()) return ToGrpc(active.status());
  FillModelInfo(*active, response);
  return grpc::Status::OK;
}

}  // namespace digmap::server
