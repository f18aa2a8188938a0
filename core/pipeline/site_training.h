// The protocols that train a site's own models from its operators' labels, with an honest
// score: the perception classifier from labelled detections (rotating held-out folds), and
// the surface (colour+depth) model from labelled orthophoto cells (leave one flight out).
// digmapd runs them on a site's stored flights; digmap-eval can run them on any flights.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"
#include "core/objects/detection.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/perception.h"
#include "core/pipeline/training.h"
#include "core/surface/colour_depth.h"
#include "core/surface/scores.h"

namespace digmap::pipeline {

// An operator's truth of one flight from its detections and their labels (detection id,
// class): every detection is a true object of its label's class, or of its own class when
// unlabelled (an unlabelled detection of a labelled flight counts as confirmed).
[[nodiscard]] FlightTruth TruthFromLabels(
    std::span<const Detection> detections,
    std::span<const std::pair<std::int64_t, ObjectClass>> labels);

struct SiteClassifierParams {
  PerceptionParams perception;
  TrainParams train;
  // With 3 or more flights, the newest max_folds are each held out once.
  int max_folds = 4;

  [[nodiscard]] absl::Status Validate() const;
};

struct SiteClassifierTraining {
  // Trained on all flights but the newest; class weights fitted on the newest.
  PerceptionModel model;
  int train_flights = 0;
  // The score. With 3 or more flights: rotating folds as in the paper's protocol (each of
  // the newest max_folds flights is the test flight once, the one before it fits the class
  // weights, the others train), counts summed over the folds, so no flight scores a model
  // that saw it. With 2: the newest, which fitted the weights (optimistic).
  ClassCounts counts;
  int folds = 0;  // 0: scored on the newest flight
  // "trained on N labelled flights, class weights on the newest; <how scored>: mean IoU x".
  std::string description;
};

// Trains a site's classifier from its labelled flights, oldest first: `dems` (the layers
// as uploaded) and `truths` (TruthFromLabels), all on `grid`. Detections for scoring are
// made as an upload makes them. FAILED_PRECONDITION for fewer than 2 flights;
// INVALID_ARGUMENT for mismatched inputs or params; errors of segmentation and training;
// CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::StatusOr<SiteClassifierTraining> TrainSiteClassifier(
    const SiteGrid& grid, std::span<const LayeredRaster* const> dems,
    std::span<const FlightTruth> truths, const SiteClassifierParams& params = {},
    const CancelToken& cancel = {});

// One flight's labelled orthophoto: its colours, the heights above its ground and the
// operator's class per cell (surface::kUndefined: unlabelled or not covered).
struct LabelledSurface {
  int rows = 0;
  int cols = 0;
  std::vector<std::uint8_t> rgb;  // rows x cols x 3
  Layer height;                   // above ground [m]
  std::vector<std::uint8_t> labels;

  [[nodiscard]] surface::ColourDepthImage Image() const { return {rows, cols, rgb, &height}; }
};

// A LabelledSurface from an orthophoto (`rgb` rows x cols x 3, `covered` 1 / 0 per cell),
// the flight's heights above ground and a label layer (class index per cell, NaN
// unlabelled): labels only where the orthophoto covers the cell. INVALID_ARGUMENT for
// sizes that differ.
[[nodiscard]] absl::StatusOr<LabelledSurface> MakeLabelledSurface(
    int rows, int cols, std::vector<std::uint8_t> rgb, std::span<const std::uint8_t> covered,
    Layer height, const Layer& labels);

struct SiteSurfaceTraining {
  surface::ColourDepthClassifier model;  // trained on every flight
  // Each flight held out once: the model of the others classifies it.
  surface::SurfaceConfusion held_out;
  int flights = 0;
  // "site: N labelled cells of M flights; held out one flight at a time: accuracy a,
  // mean IoU m".
  std::string description;
};

// Trains a site's surface model (default ColourDepthParams, the SurfaceClass names) from
// its labelled flights. FAILED_PRECONDITION for fewer than 2; errors of the classifier;
// CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::StatusOr<SiteSurfaceTraining> TrainSiteSurfaceModel(
    std::span<const LabelledSurface> flights, const CancelToken& cancel = {});

}  // namespace digmap::pipeline
