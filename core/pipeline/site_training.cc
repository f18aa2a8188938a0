// Site training protocols.
#include "core/pipeline/site_training.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/common/surface_class.h"
#include "core/pipeline/surface_training.h"

namespace digmap::pipeline {

FlightTruth TruthFromLabels(std::span<const Detection> detections,
                            std::span<const std::pair<std::int64_t, ObjectClass>> labels) {
  const std::map<std::int64_t, ObjectClass> label_of(labels.begin(), labels.end());
  FlightTruth truth;
  for (const auto& d : detections) {
    auto it = label_of.find(d.id);
    truth.objects.push_back(
        {it == label_of.end() ? d.object_class : it->second, d.footprint.cells});
  }
  return truth;
}

absl::Status SiteClassifierParams::Validate() const {
  DIGMAP_RETURN_IF_ERROR(perception.Validate());
  DIGMAP_RETURN_IF_ERROR(train.Validate());
  if (max_folds < 1) return absl::InvalidArgumentError("SiteClassifierParams.max_folds must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<SiteClassifierTraining> TrainSiteClassifier(
    const SiteGrid& grid, std::span<const LayeredRaster* const> dems,
    std::span<const FlightTruth> truths, const SiteClassifierParams& params,
    const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (dems.size() != truths.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat(dems.size(), " flights but ", truths.size(), " truths"));
  }
  if (dems.size() < 2) {
    return absl::FailedPreconditionError(
        absl::StrCat("training needs at least 2 labelled flights; got ", dems.size()));
  }
  DIGMAP_ASSIGN_OR_RETURN(auto labelled, SegmentLabelledDays(dems, truths, params.perception,
                                                             {}, cancel));
  // The flight `test` scored by model `m`: its detections against the operator's labels.
  auto evaluate = [&](const PerceptionModel& m, std::size_t test) {
    const SegmentedFlight& seg = labelled[test].segmented;
    const auto predictions = PredictNodes(seg, m.forest);
    const auto selected = SelectNodes(seg, predictions, params.perception.selection, m.weights);
    const auto detections =
        MakeDetections(*dems[test], seg, predictions, selected, params.perception);
    return EvaluateDetections(grid, detections, truths[test]).objects;
  };
  const std::size_t n = labelled.size();
  std::vector<const LabelledFlight*> train, validation;
  for (std::size_t i = 0; i + 1 < n; ++i) train.push_back(&labelled[i]);
  validation.push_back(&labelled.back());
  DIGMAP_ASSIGN_OR_RETURN(PerceptionModel model,
                          TrainModel(train, validation, params.train, cancel));
  ClassCounts counts;
  int folds = 0;
  std::string scored;
  if (n >= 3) {
    const std::size_t num_folds = std::min(static_cast<std::size_t>(params.max_folds), n);
    for (std::size_t t = n - num_folds; t < n; ++t) {
      const std::size_t v = t > 0 ? t - 1 : t + 1;
      std::vector<const LabelledFlight*> fold_train, fold_weights = {&labelled[v]};
      for (std::size_t i = 0; i < n; ++i) {
        if (i != t && i != v) fold_train.push_back(&labelled[i]);
      }
      DIGMAP_ASSIGN_OR_RETURN(auto fold_model,
                              TrainModel(fold_train, fold_weights, params.train, cancel));
      counts.Add(evaluate(fold_model, t));
    }
    folds = static_cast<int>(num_folds);
    scored = absl::StrCat("cross-validated over ", num_folds, " held-out flights");
  } else {
    counts = evaluate(model, n - 1);
    scored = "scored on the newest flight, which also fitted the class weights";
  }
  std::string description =
      absl::StrCat("trained on ", train.size(), " labelled flights, class weights on the newest; ",
                   scored, ": mean IoU ", std::round(counts.MeanIou() * 1000) / 1000);
  return SiteClassifierTraining{std::move(model), static_cast<int>(train.size()), counts, folds,
                                std::move(description)};
}

absl::StatusOr<LabelledSurface> MakeLabelledSurface(int rows, int cols,
                                                    std::vector<std::uint8_t> rgb,
                                                    std::span<const std::uint8_t> covered,
                                                    Layer height, const Layer& labels) {
  const auto n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  if (rgb.size() != 3 * n || covered.size() != n || height.rows() != rows ||
      height.cols() != cols || labels.rows() != rows || labels.cols() != cols) {
    return absl::InvalidArgumentError("orthophoto, heights and labels differ in size");
  }
  LabelledSurface out;
  out.rows = rows;
  out.cols = cols;
  out.rgb = std::move(rgb);
  out.height = std::move(height);
  out.labels.assign(n, surface::kUndefined);
  for (std::size_t i = 0; i < n; ++i) {
    const float v = labels.data()[i];
    if (std::isfinite(v) && covered[i]) out.labels[i] = static_cast<std::uint8_t>(v);
  }
  return out;
}

namespace {

absl::StatusOr<surface::ColourDepthClassifier> TrainOn(
    const std::vector<const LabelledSurface*>& flights) {
  DIGMAP_ASSIGN_OR_RETURN(auto model, surface::ColourDepthClassifier::Create(
                                          surface::ColourDepthParams{}, SurfaceClassNames()));
  for (const LabelledSurface* f : flights) DIGMAP_RETURN_IF_ERROR(model.Train(f->Image(), f->labels));
  return model;
}

}  // namespace

absl::StatusOr<SiteSurfaceTraining> TrainSiteSurfaceModel(std::span<const LabelledSurface> flights,
                                                          const CancelToken& cancel) {
  if (flights.size() < 2) {
    return absl::FailedPreconditionError(absl::StrCat(
        "training needs surface labels on at least 2 flights; got ", flights.size()));
  }
  surface::SurfaceConfusion held_out(kNumSurfaceClasses);
  for (std::size_t test = 0; test < flights.size(); ++test) {
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    std::vector<const LabelledSurface*> train;
    for (std::size_t k = 0; k < flights.size(); ++k) {
      if (k != test) train.push_back(&flights[k]);
    }
    DIGMAP_ASSIGN_OR_RETURN(auto fold, TrainOn(train));
    DIGMAP_ASSIGN_OR_RETURN(auto predicted, fold.Classify(flights[test].Image()));
    DIGMAP_RETURN_IF_ERROR(held_out.Add(predicted, flights[test].labels));
  }
  std::vector<const LabelledSurface*> all;
  for (const auto& f : flights) all.push_back(&f);
  DIGMAP_ASSIGN_OR_RETURN(auto model, TrainOn(all));
  std::string description =
      absl::StrCat("site: ", model.trained_cells(), " labelled cells of ", flights.size(),
                   " flights; held out one flight at a time: accuracy ",
                   absl::StrFormat("%.3f", held_out.accuracy()), ", mean IoU ",
                   absl::StrFormat("%.3f", held_out.mean_iou()));
  return SiteSurfaceTraining{std::move(model), std::move(held_out),
                             static_cast<int>(flights.size()), std::move(description)};
}

}  // namespace digmap::pipeline
