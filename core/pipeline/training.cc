// Training from labelled flights.
#include "core/pipeline/training.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace digmap::pipeline {

absl::StatusOr<std::vector<LabelledFlight>> SegmentLabelledDays(
    std::span<const LayeredRaster* const> dems, std::span<const FlightTruth> truths,
    const PerceptionParams& params, const EvalParams& eval, const CancelToken& cancel) {
  if (dems.size() != truths.size()) {
    return absl::InvalidArgumentError("SegmentLabelledDays: dems and truths differ in count");
  }
  std::vector<LabelledFlight> out;
  out.reserve(dems.size());
  for (std::size_t k = 0; k < dems.size(); ++k) {
    std::vector<const Layer*> previous;
    for (const LabelledFlight& f : out) previous.push_back(&f.segmented.day_ground);
    LabelledFlight lf;
    lf.dem = dems[k];
    DIGMAP_ASSIGN_OR_RETURN(lf.segmented, SegmentFlight(*dems[k], previous, params, {}, cancel));
    lf.truth = truths[k];
    lf.matches = MatchNodes(lf.segmented, lf.truth, eval);
    for (const LabelledObject& o : lf.truth.objects) {  // area labels: their own features
      if (!o.sample || o.cells.empty()) continue;
      DIGMAP_ASSIGN_OR_RETURN(const classify::DemView view,
                              classify::DemView::Create(*dems[k], lf.segmented.ground));
      DIGMAP_ASSIGN_OR_RETURN(classify::FeatureVector f,
                              classify::ComputeObjectFeatures(view, o.cells, params.features));
      lf.object_features.push_back(f);
      lf.object_labels.push_back(ToIndex(o.object_class));
    }
    out.push_back(std::move(lf));
  }
  return out;
}

absl::Status TrainParams::Validate() const {
  DIGMAP_RETURN_IF_ERROR(forest.Validate());
  return weights.Validate();
}

absl::StatusOr<PerceptionModel> TrainModel(std::span<const LabelledFlight* const> train,
                                           std::span<const LabelledFlight* const> validation,
                                           const TrainParams& params,
                                           const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  std::vector<classify::FeatureVector> features;
  std::vector<int> labels;
  for (const LabelledFlight* f : train) {
    AppendTrainingSamples(f->segmented, f->truth, f->matches, features, labels,
                          params.fragments, params.fragment_max_iou);
    features.insert(features.end(), f->object_features.begin(), f->object_features.end());
    labels.insert(labels.end(), f->object_labels.begin(), f->object_labels.end());
  }
  DIGMAP_ASSIGN_OR_RETURN(
      classify::ForestClassifier forest,
      classify::ForestClassifier::Train(features, labels, params.forest, cancel));
  PerceptionModel model{std::move(forest), classify::UnitClassWeights(), classify::Calibration{}};
  if (params.fit_weights && !validation.empty()) {
    std::vector<classify::ScoredTree> trees;
    for (const LabelledFlight* f : validation) {
      const NodePredictions pred = PredictNodes(f->segmented, model.forest);
      std::vector<classify::ScoredTree> t = ScoredTreesWithTruth(f->segmented, pred, f->matches);
      trees.insert(trees.end(), std::make_move_iterator(t.begin()),
                   std::make_move_iterator(t.end()));
    }
    classify::ClassWeightFitParams wp = params.weights;
    wp.collapse_noise = params.collapse_noise;
    DIGMAP_ASSIGN_OR_RETURN(classify::ClassWeightFit fit,
                            classify::FitClassWeights(trees, wp, cancel));
    model.weights = fit.weights;
  }
  if (params.calibrate) {
    std::vector<float> scores;
    std::vector<std::uint8_t> correct;
    PerceptionParams detect;
    detect.collapse_noise_splits = params.collapse_noise;
    for (const LabelledFlight* f : validation) {
      if (f->dem == nullptr) continue;
      const std::vector<Detection> det = DetectObjects(*f->dem, f->segmented, model, detect);
      const FlightMetrics m = EvaluateDetections(f->segmented.grid, det, f->truth);
      for (std::size_t i = 0; i < det.size(); ++i) {
        scores.push_back(std::clamp(det[i].confidence, 0.0f, 1.0f));
        correct.push_back(m.correct[i]);
      }
    }
    DIGMAP_ASSIGN_OR_RETURN(model.calibration, classify::Calibration::Fit(scores, correct));
  }
  return model;
}

}  // namespace digmap::pipeline
