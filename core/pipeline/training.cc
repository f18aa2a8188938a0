// Training from labelled flights and the simulator-trained default model.
#include "core/pipeline/training.h"

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace digmap::pipeline {

FlightTruth TruthFromSim(const sim::DayFlight& day, double min_height_m) {
  FlightTruth truth;
  const Layer* top = nullptr;
  if (day.dem.Has(layers::kMax)) {
    top = &day.dem.at(layers::kMax);
  } else if (day.dem.Has(layers::kElevation)) {
    top = &day.dem.at(layers::kElevation);
  }
  const Layer& ground = day.truth.ground;
  for (const sim::TruthObject& o : day.truth.objects) {
    LabelledObject lo;
    lo.object_class = o.object_class;
    for (CellIndex c : o.cells) {
      if (top == nullptr || c.row < 0 || c.row >= top->rows() || c.col < 0 ||
          c.col >= top->cols()) {
        continue;
      }
      const float z = top->at(c);
      const float g = ground.ValueOr(c, kMissing);
      if (IsMissing(z) || IsMissing(g) || !(z - g > min_height_m)) continue;
      lo.cells.push_back(c);
    }
    if (!lo.cells.empty()) truth.objects.push_back(std::move(lo));
  }
  return truth;
}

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
    DIGMAP_ASSIGN_OR_RETURN(lf.segmented, SegmentFlight(*dems[k], previous, params, {}, cancel));
    lf.truth = truths[k];
    lf.matches = MatchNodes(lf.segmented, lf.truth, eval);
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
  std::vector<ObjectClass> labels;
  for (const LabelledFlight* f : train) {
    AppendTrainingSamples(f->segmented, f->truth, f->matches, features, labels,
                          params.fragments_as_noise, params.fragment_max_iou);
  }
  DIGMAP_ASSIGN_OR_RETURN(
      classify::ForestClassifier forest,
      classify::ForestClassifier::Train(features, labels, params.forest, cancel));
  PerceptionModel model{std::move(forest), classify::UnitClassWeights()};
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
  return model;
}

sim::SimConfig DefaultModelSimConfig() { return sim::SimConfig::Default(); }

absl::StatusOr<PerceptionModel> TrainDefaultModel(const sim::SimConfig& config,
                                                  const PerceptionParams& params,
                                                  const TrainParams& train,
                                                  const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(sim::SiteSimulator simulator, sim::SiteSimulator::Create(config));
  if (config.num_days < 2) {
    return absl::InvalidArgumentError("the default model needs at least 2 simulated days");
  }
  std::vector<LayeredRaster> dems;
  std::vector<FlightTruth> truths;
  for (int d = 0; d < config.num_days; ++d) {
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    DIGMAP_ASSIGN_OR_RETURN(sim::DayFlight day, simulator.Day(d));
    truths.push_back(TruthFromSim(day, params.clusters.min_height_m));
    dems.push_back(std::move(day.dem));
  }
  std::vector<const LayeredRaster*> ptrs;
  for (const LayeredRaster& d : dems) ptrs.push_back(&d);
  DIGMAP_ASSIGN_OR_RETURN(std::vector<LabelledFlight> flights,
                          SegmentLabelledDays(ptrs, truths, params, {}, cancel));
  std::vector<const LabelledFlight*> tr, val;
  for (std::size_t k = 0; k < flights.size(); ++k) {
    (k + 1 == flights.size() ? val : tr).push_back(&flights[k]);
  }
  return TrainModel(tr, val, train, cancel);
}

}  // namespace digmap::pipeline
