// DetectionService.
#include "server/detection_service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/training.h"
#include "server/call_context.h"
#include "server/convert.h"
#include "server/site_models.h"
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

grpc::Status DetectionService::ListDetections(grpc::ServerContext* /*context*/,
                                              const v1::ListDetectionsRequest* request,
                                              v1::ListDetectionsResponse* response) {
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(const FlightRecord flight, store_.GetFlight(request->flight_id()));
    DIGMAP_ASSIGN_OR_RETURN(auto snap, FindSite(registry_, flight.site_id));
    std::vector<bool> wanted(kNumObjectClasses, request->classes().empty());
    for (int c : request->classes()) {
      DIGMAP_ASSIGN_OR_RETURN(const ObjectClass cls,
                              FromProto(static_cast<v1::ObjectClass>(c), "classes"));
      wanted[ToIndex(cls)] = true;
    }
    DIGMAP_ASSIGN_OR_RETURN(const Polygon area, FromProto(request->area(), "area"));
    if (!std::isfinite(request->min_confidence())) {
      return absl::InvalidArgumentError("min_confidence must be finite");
    }
    DIGMAP_ASSIGN_OR_RETURN(auto detections, store_.LoadDetections(flight.id));
    DIGMAP_ASSIGN_OR_RETURN(auto labels, store_.GetLabels(flight.id));
    std::map<std::int64_t, ObjectClass> label_of(labels.begin(), labels.end());
    for (const auto& d : detections) {
      if (!wanted[ToIndex(d.object_class)] || d.confidence < request->min_confidence()) continue;
      if (!area.empty() && !PolygonContains(area, d.box.center)) continue;
      auto* out = response->add_detections();
      *out = ToProto(d, snap->site.grid, flight.id);
      if (auto it = label_of.find(d.id); it != label_of.end()) out->set_label(ToProto(it->second));
    }
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status DetectionService::LabelDetections(grpc::ServerContext* /*context*/,
                                               const v1::LabelDetectionsRequest* request,
                                               v1::LabelDetectionsResponse* response) {
  auto run = [&]() -> absl::Status {
    DIGMAP_RETURN_IF_ERROR(store_.GetFlight(request->flight_id()).status());
    if (request->labels().empty()) return absl::InvalidArgumentError("no labels given");
    std::vector<std::pair<std::int64_t, ObjectClass>> labels;
    for (const auto& l : request->labels()) {
      DIGMAP_ASSIGN_OR_RETURN(const ObjectClass cls,
                              FromProto(l.object_class(), "labels.object_class"));
      labels.emplace_back(l.detection_id(), cls);
    }
    DIGMAP_RETURN_IF_ERROR(store_.SetLabels(request->flight_id(), labels));
    response->set_labelled(static_cast<int>(labels.size()));
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status DetectionService::TrainClassifier(grpc::ServerContext* context,
                                               const v1::TrainClassifierRequest* request,
                                               v1::ModelInfo* response) {
  auto run = [&]() -> absl::Status {
    const CancelToken cancel = TokenFor(context);
    DIGMAP_ASSIGN_OR_RETURN(auto snap, FindSite(registry_, request->site_id()));
    std::lock_guard lock(train_mu_);
    // The labelled flights, oldest first, with their DEMs and truths.
    std::vector<LayeredRaster> dems;
    std::vector<pipeline::FlightTruth> truths;
    for (const auto& f : snap->flights) {
      if (!request->flight_ids().empty() &&
          std::find(request->flight_ids().begin(), request->flight_ids().end(), f.id) ==
              request->flight_ids().end()) {
        continue;
      }
      DIGMAP_ASSIGN_OR_RETURN(auto labels, store_.GetLabels(f.id));
      if (labels.empty()) continue;
      std::map<std::int64_t, ObjectClass> label_of(labels.begin(), labels.end());
      DIGMAP_ASSIGN_OR_RETURN(auto detections, store_.LoadDetections(f.id));
      pipeline::FlightTruth truth;
      for (const auto& d : detections) {
        auto it = label_of.find(d.id);
        truth.objects.push_back(
            {it == label_of.end() ? d.object_class : it->second, d.footprint.cells});
      }
      DIGMAP_ASSIGN_OR_RETURN(auto layers, store_.LoadLayers(f.id));
      for (const char* derived : {flight_layers::kDayGround, flight_layers::kGround}) {
        layers.Remove(derived);
      }
      dems.push_back(std::move(layers));
      truths.push_back(std::move(truth));
    }
    if (dems.size() < 2) {
      return absl::FailedPreconditionError(
          absl::StrCat("training needs at least 2 labelled flights; site ", snap->site.id, " has ",
                       dems.size()));
    }
    std::vector<const LayeredRaster*> dem_ptrs;
    for (const auto& d : dems) dem_ptrs.push_back(&d);
    DIGMAP_ASSIGN_OR_RETURN(auto labelled, pipeline::SegmentLabelledDays(
                                               dem_ptrs, truths, options_.perception, {}, cancel));
    // The flight `test` scored by a model trained on `train` (class weights fitted on
    // `weights`): detections as an upload would get them, against the operator's labels.
    auto evaluate = [&](const pipeline::PerceptionModel& m, std::size_t test) {
      const pipeline::SegmentedFlight& seg = labelled[test].segmented;
      const auto predictions = pipeline::PredictNodes(seg, m.forest);
      const auto selected =
          pipeline::SelectNodes(seg, predictions, options_.perception.selection, m.weights);
      const auto detections =
          pipeline::MakeDetections(dems[test], seg, predictions, selected, options_.perception);
      return pipeline::EvaluateDetections(snap->site.grid, detections, truths[test]).objects;
    };
    const std::size_t n = labelled.size();
    // The active model: trained on all but the newest flight, class weights fitted on it.
    std::vector<const pipeline::LabelledFlight*> train, validation;
    for (std::size_t i = 0; i + 1 < n; ++i) train.push_back(&labelled[i]);
    validation.push_back(&labelled.back());
    DIGMAP_ASSIGN_OR_RETURN(auto model, pipeline::TrainModel(train, validation, {}, cancel));
    // Its score. With 3 or more labelled flights: rotating folds as in the paper's protocol
    // (each of the newest kMaxFolds flights is the test flight once, the one before it fits
    // the class weights, the others train), counts summed over the folds, so no flight
    // scores a model that saw it. With 2: the newest, which fitted the weights (optimistic).
    constexpr std::size_t kMaxFolds = 4;
    pipeline::ClassCounts counts;
    std::string scored;
    if (n >= 3) {
      const std::size_t folds = std::min(kMaxFolds, n);
      for (std::size_t t = n - folds; t < n; ++t) {
        const std::size_t v = t > 0 ? t - 1 : t + 1;
        std::vector<const pipeline::LabelledFlight*> fold_train, fold_weights = {&labelled[v]};
        for (std::size_t i = 0; i < n; ++i) {
          if (i != t && i != v) fold_train.push_back(&labelled[i]);
        }
        DIGMAP_ASSIGN_OR_RETURN(auto fold_model,
                                pipeline::TrainModel(fold_train, fold_weights, {}, cancel));
        counts.Add(evaluate(fold_model, t));
      }
      scored = absl::StrCat("cross-validated over ", folds, " held-out flights");
    } else {
      counts = evaluate(model, n - 1);
      scored = "scored on the newest flight, which also fitted the class weights";
    }
    const auto iou = counts.Iou();
    DIGMAP_ASSIGN_OR_RETURN(
        auto active, models_.SetSiteModel(
                         snap->site.id, model,
                         absl::StrCat("trained on ", train.size(),
                                      " labelled flights, class weights on the newest; ", scored,
                                      ": mean IoU ", std::round(counts.MeanIou() * 1000) / 1000)));
    FillModelInfo(active, response);
    for (ObjectClass c : kAllObjectClasses) {
      const int i = ToIndex(c);
      auto* s = response->add_evaluation();
      s->set_object_class(ToProto(c));
      s->set_iou(std::isnan(iou[i]) ? 0.0 : iou[i]);
      s->set_support(static_cast<int>(counts.tp[i] + counts.fn[i]));
    }
    response->set_mean_iou(counts.MeanIou());
    spdlog::info("site {}: trained model {} ({}: mean IoU {:.3f})", snap->site.id, active.record.id,
                 scored, counts.MeanIou());
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status DetectionService::GetModelInfo(grpc::ServerContext* /*context*/,
                                            const v1::GetModelInfoRequest* request,
                                            v1::ModelInfo* response) {
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(auto snap, FindSite(registry_, request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(auto active, models_.Get(snap->site.id));
    FillModelInfo(active, response);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

}  // namespace digmap::server
