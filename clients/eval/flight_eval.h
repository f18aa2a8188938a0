// Evaluation of one flight under a model: the paper's metrics, failure counts, ground error
// and the debug dumps (DIGMAP_EVAL_DEBUG, _FRAGMENTS, _SPECKS), shared by digmap-eval's
// protocols.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/grid/layer.h"
#include "core/grid/raster.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/perception.h"
#include "core/pipeline/training.h"

namespace digmap::eval {

namespace pl = digmap::pipeline;

struct DayResult {
  std::string name;
  pl::FlightMetrics metrics;
  pl::ClassCounts strict_objects;  // object level without implicit noise objects
  // Selection accuracy over trees with a split: weighted + noise collapse (the pipeline's
  // default), weighted, unweighted, No-SC, Max-SC.
  std::array<double, 5> selection{};
  int split_trees = 0;
  double seconds_train = 0.0;
  pl::GroundError ground;  // heights' ground against the true ground (cells == 0: none)
  // Per detection: calibrated confidence and whether it is right (for calibration error).
  std::vector<float> scores;
  std::vector<std::uint8_t> correct;
  // Per class: true objects, and those some candidate node matches (IoU >= 0.5): what
  // segmentation makes reachable for the selection and classification.
  std::array<std::int64_t, kNumObjectClasses> true_objects{};
  std::array<std::int64_t, kNumObjectClasses> reachable{};

  // Adds another flight's counts (IoU over pooled counts), failures, confusion, scores; the
  // ground error and selection accuracies are averaged by the caller.
  void Pool(const DayResult& other);
};

// "%.4f", or a dash for NaN; JSON number or null.
[[nodiscard]] std::string Fmt(double v);
[[nodiscard]] std::string JsonNum(double v);

// The flight's detections under `model` (DetectObjects) against its truth; the ground error
// when `true_ground` has cells.
[[nodiscard]] DayResult EvaluateFlight(const std::string& name, const LayeredRaster& dem,
                                       const pl::LabelledFlight& flight,
                                       const pl::PerceptionModel& model,
                                       const pl::PerceptionParams& params,
                                       const Layer& true_ground);

}  // namespace digmap::eval
