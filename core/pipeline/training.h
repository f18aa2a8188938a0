// Training a perception model from labelled flights, and the default model trained on
// simulated days so a fresh server classifies out of the box.
#pragma once

#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "core/classify/class_weights.h"
#include "core/classify/forest.h"
#include "core/common/cancel.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/perception.h"
#include "core/sim/site_simulator.h"

namespace digmap::pipeline {

// A flight segmented and matched against its truth.
struct LabelledFlight {
  SegmentedFlight segmented;
  FlightTruth truth;
  NodeMatches matches;
};

// The truth of a simulated day: objects with their visible footprint, i.e. their cells
// whose top surface stands more than `min_height_m` above the day's true ground.
[[nodiscard]] FlightTruth TruthFromSim(const sim::DayFlight& day, double min_height_m = 0.5);

// Segments the days of one site in order; day k sees the grounds of days 0..k-1 as its
// previous days (as the server does), then matches each against its truth.
[[nodiscard]] absl::StatusOr<std::vector<LabelledFlight>> SegmentLabelledDays(
    std::span<const LayeredRaster* const> dems, std::span<const FlightTruth> truths,
    const PerceptionParams& params, const EvalParams& eval = {},
    const CancelToken& cancel = {});

struct TrainParams {
  classify::ForestParams forest;
  classify::ClassWeightFitParams weights;
  bool fit_weights = true;  // on the validation flights (unit weights when none)
  bool fragments_as_noise = true;  // see AppendTrainingSamples
  double fragment_max_iou = 0.5;    // see AppendTrainingSamples (0.25, 0.1 were worse)
  bool collapse_noise = true;      // the selection the weights are fitted for

  [[nodiscard]] absl::Status Validate() const;
};

// Forest on the samples of `train` (AppendTrainingSamples), class weights fitted by LM on
// the trees of `validation` (classified by that forest). INVALID_ARGUMENT when the training
// flights give fewer than 2 classes.
[[nodiscard]] absl::StatusOr<PerceptionModel> TrainModel(
    std::span<const LabelledFlight* const> train,
    std::span<const LabelledFlight* const> validation, const TrainParams& params = {},
    const CancelToken& cancel = {});

// The simulated site the default model learns from: SimConfig::Default() (layout 0,
// 6 days, seed 1). The hold-out layout (1) is never used.
[[nodiscard]] sim::SimConfig DefaultModelSimConfig();

// Simulates `config`, segments its days, trains the forest on all days but the last and
// fits the class weights on the last. Deterministic for a config. Takes a few seconds on
// the default config (see docs/evaluation.md).
[[nodiscard]] absl::StatusOr<PerceptionModel> TrainDefaultModel(
    const sim::SimConfig& config = DefaultModelSimConfig(),
    const PerceptionParams& params = {}, const TrainParams& train = {},
    const CancelToken& cancel = {});

}  // namespace digmap::pipeline
