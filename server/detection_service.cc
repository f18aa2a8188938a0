// DetectionService: request conversion and SiteState calls.
#include "server/detection_service.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/common/status_macros.h"
#include "core/pipeline/labelling.h"
#include "core/sitemap/site_queries.h"
#include "server/convert.h"
#include "server/status_util.h"

namespace digmap::server {
namespace {

// The per-class held-out scores of a training.
void FillEvaluation(const pipeline::ClassCounts& counts, v1::ModelInfo* out) {
  const auto iou = counts.Iou();
  for (ObjectClass c : kAllObjectClasses) {
    const int i = ToIndex(c);
    auto* s = out->add_evaluation();
    s->set_object_class(ToProto(c));
    s->set_iou(std::isnan(iou[i]) ? 0.0 : iou[i]);
    s->set_support(static_cast<int>(counts.tp[i] + counts.fn[i]));
  }
  out->set_mean_iou(counts.MeanIou());
}

// A stored model's metadata, with the evaluation stored with it (none for the default and
// imported models).
void FillModelInfo(const ModelRecord& record, v1::ModelInfo* out) {
  out->set_model_id(record.id);
  out->set_site_id(record.site_id);
  out->set_description(record.description);
  out->set_created_unix(record.created_unix);
  out->set_feature_version(classify::kFeatureVersion);
  if (auto counts = DecodeModelEvaluation(record.evaluation)) FillEvaluation(*counts, out);
}

// The answer of a call that made (or reads) the site's active model.
grpc::Status ActiveModelInfo(const absl::StatusOr<ActiveModel>& active, v1::ModelInfo* out) {
  if (!active.ok()) return ToGrpc(active.status());
  FillModelInfo(active->record, out);
  out->set_active(true);
  return grpc::Status::OK;
}

v1::ReclassificationState StateToProto(ReclassificationState state) {
  switch (state) {
    case ReclassificationState::kNone: return v1::RECLASSIFICATION_STATE_UNSPECIFIED;
    case ReclassificationState::kQueued: return v1::RECLASSIFICATION_STATE_QUEUED;
    case ReclassificationState::kRunning: return v1::RECLASSIFICATION_STATE_RUNNING;
    case ReclassificationState::kDone: return v1::RECLASSIFICATION_STATE_DONE;
    case ReclassificationState::kFailed: return v1::RECLASSIFICATION_STATE_FAILED;
  }
  return v1::RECLASSIFICATION_STATE_UNSPECIFIED;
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

grpc::Status DetectionService::LabelArea(grpc::ServerContext* context,
                                         const v1::LabelAreaRequest* request,
                                         v1::AreaLabel* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto run = [&]() -> absl::Status {
    pipeline::AreaLabel label;
    DIGMAP_ASSIGN_OR_RETURN(label.object_class,
                            FromProto(request->object_class(), "object_class"));
    if (request->area().vertices_size() > pipeline::kMaxAreaLabelVertices) {
      return absl::InvalidArgumentError(
          absl::StrCat("area has ", request->area().vertices_size(), " vertices; at most ",
                       pipeline::kMaxAreaLabelVertices));
    }
    if (request->area().vertices_size() > 0) {
      DIGMAP_ASSIGN_OR_RETURN(label.area, FromProto(request->area(), "area"));
    } else if (request->has_box()) {
      const v1::OrientedBox& b = request->box();
      if (!std::isfinite(b.center().x()) || !std::isfinite(b.center().y()) ||
          !std::isfinite(b.yaw()) || !(b.length() > 0) || !(b.width() > 0) ||
          !std::isfinite(b.length()) || !std::isfinite(b.width())) {
        return absl::InvalidArgumentError(
            "box: centre and yaw must be finite, length and width finite and > 0");
      }
      label.area = OrientedBox{{b.center().x(), b.center().y()}, b.length(), b.width(), b.yaw()}
                       .ToPolygon();
    } else {
      return absl::InvalidArgumentError("give the area as a polygon or an oriented box");
    }
    DIGMAP_ASSIGN_OR_RETURN(const LabelledArea stored,
                            sites_.LabelArea(request->flight_id(), label));
    response->set_id(stored.record.id);
    response->set_flight_id(stored.record.flight_id);
    response->set_object_class(ToProto(stored.record.object_class));
    *response->mutable_area() = ToProto(stored.record.area);
    response->set_num_cells(static_cast<int>(stored.num_cells));
    for (std::int64_t id : stored.replaced_detections) response->add_replaced_detection_ids(id);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status DetectionService::RankForLabelling(grpc::ServerContext* context,
                                                const v1::RankForLabellingRequest* request,
                                                v1::RankForLabellingResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  constexpr int kDefaultLimit = 20, kMaxLimit = 1000;
  auto run = [&]() -> absl::Status {
    if (request->limit() < 0 || request->limit() > kMaxLimit) {
      return absl::InvalidArgumentError(
          absl::StrCat("limit ", request->limit(), " is not in [0, ", kMaxLimit, "]"));
    }
    const int limit = request->limit() == 0 ? kDefaultLimit : request->limit();
    std::vector<std::int64_t> flights;
    if (request->flight_id() != 0) {
      flights.push_back(request->flight_id());
    } else if (request->site_id() != 0) {
      DIGMAP_ASSIGN_OR_RETURN(const auto site, sites_.Get(request->site_id()));
      for (const FlightRecord& f : site->flights) flights.push_back(f.id);
    } else {
      return absl::InvalidArgumentError("give a flight_id or a site_id");
    }
    std::vector<pipeline::LabellingCandidate> all;
    std::map<std::pair<std::int64_t, std::int64_t>, const Detection*> by_id;
    std::vector<FlightDetections> listed;
    listed.reserve(flights.size());
    for (std::int64_t f : flights) {
      auto dets = sites_.Detections(f);
      // A flight deleted since the site's snapshot was read is no candidate.
      if (request->flight_id() == 0 && absl::IsNotFound(dets.status())) continue;
      DIGMAP_RETURN_IF_ERROR(dets.status());
      listed.push_back(*std::move(dets));
      const FlightDetections& d = listed.back();
      std::vector<std::int64_t> labelled;
      for (const auto& [id, cls] : d.labels) labelled.push_back(id);
      auto ranked = pipeline::RankForLabelling(f, d.detections, labelled);
      all.insert(all.end(), ranked.begin(), ranked.end());
      for (const Detection& det : d.detections) by_id[{f, det.id}] = &det;
    }
    std::sort(all.begin(), all.end(), pipeline::LabelBefore);
    response->set_unlabelled(static_cast<int>(all.size()));
    double gain = 0.0;
    for (std::size_t i = 0; i < all.size() && i < static_cast<std::size_t>(limit); ++i) {
      const pipeline::LabellingCandidate& c = all[i];
      auto* out = response->add_candidates();
      out->set_flight_id(c.flight_id);
      out->set_detection_id(c.detection_id);
      out->set_object_class(ToProto(c.object_class));
      out->set_runner_up(ToProto(c.runner_up));
      out->set_top_share(c.top_share);
      out->set_second_share(c.second_share);
      out->set_margin(c.margin);
      out->set_vote_entropy(c.vote_entropy);
      out->set_expected_gain(c.expected_gain);
      out->set_num_cells(c.num_cells);
      *out->mutable_box() = ToProto(by_id.at({c.flight_id, c.detection_id})->box);
      gain += c.expected_gain;
    }
    response->set_expected_gain(gain);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status DetectionService::TrainClassifier(grpc::ServerContext* context,
                                               const v1::TrainClassifierRequest* request,
                                               v1::ModelInfo* response) {
  std::optional<Principal> who;
  if (auto denied = access_.Check(context, &who); !denied.ok()) return denied;
  if (auto st = Admit(memory_, "training a classifier"); !st.ok()) return ToGrpc(st);
  // The table checked the site trained; the caller must be allowed on the others too.
  const std::vector<std::int64_t> others(request->other_site_ids().begin(),
                                         request->other_site_ids().end());
  for (std::int64_t other : others) {
    if (who && !who->MayUseSite(other)) {
      return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                          absl::StrCat("this token may not use site ", other,
                                       " (other_site_ids)"));
    }
  }
  const CallWatcher::Watch call = calls_.Begin(context);
  const std::vector<std::int64_t> flight_ids(request->flight_ids().begin(),
                                             request->flight_ids().end());
  auto trained = sites_.TrainClassifier(request->site_id(), flight_ids, call.token(), others);
  if (!trained.ok()) return ToGrpc(trained.status());
  // The evaluation is stored with the model; the rest of the report comes with this answer.
  if (grpc::Status st = ActiveModelInfo(trained->model, response); !st.ok()) return st;
  const auto accuracy = pipeline::ClassAccuracy(trained->confusion);
  for (int i = 0; i < response->evaluation_size(); ++i) {
    auto* score = response->mutable_evaluation(i);
    const int k = static_cast<int>(score->object_class()) - 1;
    if (k < 0 || k >= kNumObjectClasses) continue;
    score->set_accuracy(accuracy[k]);
    score->set_labels(static_cast<int>(trained->labels[k]));
  }
  response->set_held_out_flights(trained->folds);
  response->set_train_flights(trained->train_flights);
  response->set_other_site_flights(trained->other_site_flights);
  for (const auto& row : trained->confusion) {
    for (std::int64_t n : row) response->add_confusion(n);
  }
  for (const std::string& w : trained->warnings) response->add_warnings(w);
  return grpc::Status::OK;
}

grpc::Status DetectionService::GetModelInfo(grpc::ServerContext* context,
                                            const v1::GetModelInfoRequest* request,
                                            v1::ModelInfo* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  return ActiveModelInfo(sites_.Classifier(request->site_id()), response);
}

grpc::Status DetectionService::ListModels(grpc::ServerContext* context,
                                          const v1::ListModelsRequest* request,
                                          v1::ListModelsResponse* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto run = [&]() -> absl::Status {
    DIGMAP_ASSIGN_OR_RETURN(const ActiveModel active, sites_.Classifier(request->site_id()));
    DIGMAP_ASSIGN_OR_RETURN(const auto models, sites_.ListModels(request->site_id()));
    for (const ModelRecord& m : models) {
      auto* info = response->add_models();
      FillModelInfo(m, info);
      info->set_active(m.id == active.record.id);
    }
    response->set_active_model_id(active.record.id);
    return absl::OkStatus();
  };
  return ToGrpc(run());
}

grpc::Status DetectionService::ActivateModel(grpc::ServerContext* context,
                                             const v1::ActivateModelRequest* request,
                                             v1::ModelInfo* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  return ActiveModelInfo(sites_.ActivateModel(request->site_id(), request->model_id()), response);
}

grpc::Status DetectionService::ExportModel(grpc::ServerContext* context,
                                           const v1::ExportModelRequest* request,
                                           v1::ExportedModel* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto model = sites_.ExportModel(request->model_id());
  if (!model.ok()) return ToGrpc(model.status());
  response->set_model(std::string(model->bytes.begin(), model->bytes.end()));
  model->bytes.clear();
  FillModelInfo(*model, response->mutable_info());
  return grpc::Status::OK;
}

grpc::Status DetectionService::ImportModel(grpc::ServerContext* context,
                                           const v1::ImportModelRequest* request,
                                           v1::ModelInfo* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  if (auto st = Admit(memory_, "a model import"); !st.ok()) return ToGrpc(st);
  const std::string description =
      request->description().empty() ? "imported" : request->description();
  return ActiveModelInfo(sites_.ImportModel(request->site_id(), request->model(), description),
                         response);
}

grpc::Status DetectionService::GetReclassification(grpc::ServerContext* context,
                                                   const v1::GetReclassificationRequest* request,
                                                   v1::Reclassification* response) {
  if (auto denied = access_.Check(context); !denied.ok()) return denied;
  auto job = sites_.Reclassification(request->site_id());
  if (!job.ok()) return ToGrpc(job.status());
  response->set_site_id(job->site_id);
  response->set_model_id(job->model_id);
  response->set_state(StateToProto(job->state));
  response->set_flights_done(job->flights_done);
  response->set_flights_total(job->flights_total);
  response->set_seconds(job->seconds);
  if (!job->error.ok()) response->set_error(job->error.ToString());
  return grpc::Status::OK;
}

}  // namespace digmap::server
