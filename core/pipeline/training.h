// Training a perception model from labelled flights (the site's own, or any other source of
// labelled DEMs such as the simulator: see clients/simdata for the default model).
#pragma once

#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "core/classify/class_weights.h"
#include "core/classify/forest.h"
#include "core/common/cancel.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/perception.h"

namespace digmap::pipeline {

// A flight segmented and matched against its truth.
struct LabelledFlight {
  SegmentedFlight segmented;
  FlightTruth truth;
  NodeMatches matches;
  const LayeredRaster* dem = nullptr;  // the flight's DEM (not owned), for detections
  // Training samples of the truth objects marked `sample` (area labels): features of their
  // own cells and their class index, whether or not a tree node matches them.
  std::vector<classify::FeatureVector> object_features;
  std::vector<int> object_labels;
};

// Segments the days of one site in order; day k sees the grounds of days 0..k-1 as its
// previous days (as the server does), then matches each against its truth; the truth
// objects marked `sample` get their own features (LabelledFlight::object_features).
[[nodiscard]] absl::StatusOr<std::vector<LabelledFlight>> SegmentLabelledDays(
    std::span<const LayeredRaster* const> dems, std::span<const FlightTruth> truths,
    const PerceptionParams& params, const EvalParams& eval = {},
    const CancelToken& cancel = {});

struct TrainParams {
  classify::ForestParams forest;
  classify::ClassWeightFitParams weights;
  bool fit_weights = true;  // on the validation flights (unit weights when none)
  FragmentLabel fragments = FragmentLabel::kPart;  // see AppendTrainingSamples
  double fragment_max_iou = 0.5;    // see AppendTrainingSamples (0.25, 0.1 were worse)
  bool collapse_noise = true;      // the selection the weights are fitted for
  bool calibrate = true;           // fit the confidence calibration on the validation flights
                                   // (those with a dem)

  [[nodiscard]] absl::Status Validate() const;
};

// Forest on the samples of `train` (AppendTrainingSamples and the object samples), class weights fitted by LM on
// the trees of `validation` (classified by that forest), then the confidence calibration on
// the validation flights' detections (identity without validation flights). INVALID_ARGUMENT when the training
// flights give fewer than 2 classes.
[[nodiscard]] absl::StatusOr<PerceptionModel> TrainModel(
    std::span<const LabelledFlight* const> train,
    std::span<const LabelledFlight* const> validation, const TrainParams& params = {},
    const CancelToken& cancel = {});

}  // namespace digmap::pipeline
