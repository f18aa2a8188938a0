// The protocols that train a site's own models from its operators' labels, with an honest
// score: the perception classifier from labelled detections (rotating held-out folds), and
// the surface (colour+depth) model from labelled orthophoto cells (leave one flight out).
// digmapd runs them on a site's stored flights; digmap-eval can run them on any flights.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/grid/geometry.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"
#include "core/objects/detection.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/perception.h"
#include "core/pipeline/training.h"
#include "core/surface/colour_depth.h"
#include "core/surface/scores.h"

namespace digmap::pipeline {

// An operator's area label: the object of `object_class` the flight shows inside `area`
// (world coordinates), for objects the detector missed, merged or split.
struct AreaLabel {
  ObjectClass object_class = ObjectClass::kNoise;
  Polygon area;
};
inline constexpr int kMaxAreaLabelVertices = 256;
inline constexpr float kAreaObjectMinHeight = 0.5f;  // [m] above the flight's ground

// INVALID_ARGUMENT (naming the problem) for fewer than 3 or more than kMaxAreaLabelVertices
// vertices, a coordinate that is not finite, a vertex outside the grid's extent, a repeated
// consecutive vertex, a self-intersecting polygon or one of (almost) no area.
[[nodiscard]] absl::Status ValidateAreaPolygon(const SiteGrid& grid, const Polygon& area);

// The object an area label makes: the cells whose centre is inside `area` and whose top
// surface (the DEM's) stands more than kAreaObjectMinHeight above `ground` (the flight's
// stored ground). INVALID_ARGUMENT when the DEM has no top surface or the ground is of
// another size.
[[nodiscard]] absl::StatusOr<std::vector<CellIndex>> AreaObjectCells(const LayeredRaster& dem,
                                                                     const Layer& ground,
                                                                     const Polygon& area);

// The area labels of a flight as truth objects (AreaObjectCells, marked `sample`); where two
// overlap, the later label takes the shared cells. Errors of AreaObjectCells.
[[nodiscard]] absl::StatusOr<std::vector<LabelledObject>> AreaObjects(
    const LayeredRaster& dem, const Layer& ground, std::span<const AreaLabel> areas);

// An operator's truth of one flight from its detections, their labels (detection id,
// class) and its area objects (AreaObjects): every detection is a true object of its
// label's class, or of its own class when unlabelled (an unlabelled detection of a labelled
// flight counts as confirmed), except a detection with more than half of its cells in an
// area object, which the area object replaces. Cells in no object stay unlabelled (not
// noise: only a detection labelled noise is a noise object).
[[nodiscard]] FlightTruth TruthFromLabels(
    std::span<const Detection> detections,
    std::span<const std::pair<std::int64_t, ObjectClass>> labels,
    std::span<const LabelledObject> areas = {});

// The detections (ids) an area object replaces: more than half of their cells in it.
[[nodiscard]] std::vector<std::int64_t> DetectionsReplacedBy(
    std::span<const Detection> detections, const LabelledObject& area);

struct SiteClassifierParams {
  PerceptionParams perception;
  TrainParams train;
  // With 3 or more flights, the newest max_folds are each held out once.
  int max_folds = 4;
  // A class with fewer labelled objects than this gets a warning in the report.
  int min_class_labels = 10;

  [[nodiscard]] absl::Status Validate() const;
};

struct SiteClassifierTraining {
  // Trained on all flights but the newest; class weights fitted on the newest.
  PerceptionModel model;
  int train_flights = 0;       // of the site
  int other_site_flights = 0;  // of other sites (OtherSiteFlights), in every training set
  // The score. With 3 or more flights: rotating folds as in the paper's protocol (each of
  // the newest max_folds flights is the test flight once, the one before it fits the class
  // weights, the others train), counts summed over the folds, so no flight scores a model
  // that saw it. With 2: the newest, which fitted the weights (optimistic).
  ClassCounts counts;
  int folds = 0;  // 0: scored on the newest flight
  // "trained on N labelled flights, class weights on the newest; <how scored>: mean IoU x".
  std::string description;
  // The honest report: the held-out confusion matrix (object level, summed like `counts`;
  // [true][predicted], index kNumObjectClasses = none), the labelled objects per class over
  // all the flights (the truths' objects), and a warning per class with fewer than
  // params.min_class_labels of them.
  ConfusionMatrix confusion{};
  std::array<std::int64_t, kNumObjectClasses> labels{};
  std::vector<std::string> warnings;
};

// Per class, the share of its held-out true objects detected whole and classified right
// (confusion[c][c] over the row; NaN for a class with none).
[[nodiscard]] std::array<double, kNumObjectClasses> ClassAccuracy(const ConfusionMatrix& confusion);

// Labelled flights of another site that join a site's training (multi-site training): the
// site's layers as uploaded, oldest first, and their truths, all on the site's grid.
struct OtherSiteFlights {
  std::vector<const LayeredRaster*> dems;
  std::vector<FlightTruth> truths;
};

// Trains a site's classifier from its labelled flights, oldest first: `dems` (the layers
// as uploaded) and `truths` (TruthFromLabels), all on `grid`. The flights of `others` (each
// segmented as its own site's days) join the training set of the model and of every fold,
// but are never held out nor fit the class weights: the score stays the site's own. Detections for scoring are
// made as an upload makes them. FAILED_PRECONDITION for fewer than 2 flights;
// INVALID_ARGUMENT for mismatched inputs or params; errors of segmentation and training;
// CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::StatusOr<SiteClassifierTraining> TrainSiteClassifier(
    const SiteGrid& grid, std::span<const LayeredRaster* const> dems,
    std::span<const FlightTruth> truths, const SiteClassifierParams& params = {},
    const CancelToken& cancel = {}, std::span<const OtherSiteFlights> others = {});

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
