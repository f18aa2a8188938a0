// The per-flight perception chain: DEM -> ground -> clusters -> subcluster trees ->
// classification and eq. (1) selection -> detections (DESIGN.md steps 2-5).
#pragma once

#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/classify/calibration.h"
#include "core/classify/class_weights.h"
#include "core/classify/features.h"
#include "core/classify/forest.h"
#include "core/common/cancel.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"
#include "core/ground/ground.h"
#include "core/objects/detection.h"
#include "core/segment/clusters.h"
#include "core/segment/groups.h"
#include "core/segment/subclusters.h"

namespace digmap::pipeline {

// How the competing subclusters are chosen.
enum class SelectionMode {
  kWeighted,         // eq. (1) with the model's class weights (the paper's method)
  kUnweighted,       // eq. (1) with unit weights
  kNoSubclusters,    // baseline No-SC: every cluster as it is
  kMaxSubclusters,   // baseline Max-SC: the leaves of every tree
};

struct PerceptionParams {
  ground::GroundParams ground;
  segment::ClusterParams clusters;
  segment::SubclusterParams subclusters;
  segment::GroupParams groups;  // competing groupings of nearby clusters (digmap extension)
  classify::FeatureParams features;
  SelectionMode selection = SelectionMode::kWeighted;
  int min_detection_cells = 1;  // selected nodes with fewer cells are dropped
  // kWeighted / kUnweighted: a noise node whose selected parts are all noise is kept whole
  // (classify::SelectCut's collapse_noise; a digmap extension of eq. (1)).
  bool collapse_noise_splits = true;

  [[nodiscard]] absl::Status Validate() const;
};

// A trained classifier with its subcluster class weights and confidence calibration.
struct PerceptionModel {
  classify::ForestClassifier forest;
  classify::ClassWeights weights = classify::UnitClassWeights();
  // Maps a detection's vote share to the observed share of correct detections on flights
  // the forest was not trained on (identity when not fitted).
  classify::Calibration calibration;

  // Bytes: "DIGMAP-MODEL 2\nweights: w0 ... w6\ncalibration: x:y ...\n" followed by the
  // forest's bytes (ForestClassifier::ToBytes); version 1 (no calibration line) is read with
  // the identity. FromBytes refuses what the forest refuses (version, class list:
  // FAILED_PRECONDITION) and a bad envelope (DATA_LOSS).
  [[nodiscard]] absl::StatusOr<std::string> ToBytes() const;
  [[nodiscard]] static absl::StatusOr<PerceptionModel> FromBytes(const std::string& bytes);
  [[nodiscard]] absl::Status SaveFile(const std::string& path) const;
  [[nodiscard]] static absl::StatusOr<PerceptionModel> LoadFile(const std::string& path);
};

// Model-independent part of one flight: ground, clusters, trees and per-node features.
struct SegmentedFlight {
  SiteGrid grid;
  Layer day_ground;          // this day's accepted ground [m] (NaN off): later flights' input
  Layer ground;              // the ground heights are above: this day's, else an earlier
                             // flight's moved by the change around it, else filled; NaN
                             // where no ground is within reach (ground::FlightGround)
  std::vector<std::uint8_t> ground_source;  // ground::GroundSource per cell
  Layer height_above_ground; // top surface above `ground` [m]
  std::int64_t ground_bump_cells = 0;       // flat-read pile cells removed from the ground
  ground::HistoryStats ground_history;
  std::vector<segment::Cluster> clusters;      // after grouping (segment::GroupClusters)
  std::vector<segment::SubclusterTree> trees;  // one per cluster
  // Per tree, per node: features and the aligned frame (for boxes).
  std::vector<std::vector<classify::FeatureVector>> node_features;
  std::vector<std::vector<classify::ObjectPoints>> node_points;  // only when kept (see below)
  // Wall time of the stages [s].
  double seconds_ground = 0.0;    // day ground, piles, history, holes, height
  double seconds_clusters = 0.0;
  double seconds_trees = 0.0;     // subcluster trees
  double seconds_features = 0.0;  // features of every tree node
};

struct SegmentOptions {
  bool keep_node_points = false;  // keep ObjectPoints per node (bird's-eye images, tests)
};

// Reusable buffers of the chain (ground, clusters, subcluster trees, the consistency
// copies). Repeated calls on grids of the same size reuse the allocations, which on these
// machines matters: a first touch costs ~10 us per 4 KiB page. Not thread-safe.
struct PerceptionWorkspace {
  ground::GroundWorkspace ground;
  ground::FlightGround flight_ground;
  segment::ClusterWorkspace clusters;
  segment::SubclusterWorkspace subclusters;
};

// Ground for this flight given the previous days' grounds (each the `day_ground` of an
// earlier SegmentedFlight on the same grid, oldest first; may be empty; or a history
// already folded from them, see ground::EarlierGrounds):
// ground::EstimateFlightGround on the DEM's lowest and top surfaces. Then clusters,
// subcluster trees, and features of every tree node.
// INVALID_ARGUMENT for bad params or a previous ground of another size; FAILED_PRECONDITION
// when the DEM has no flat ground; errors of the stages; CANCELLED / DEADLINE_EXCEEDED from
// `cancel`. The second form writes into `out`, reusing its layers and `workspace`.
[[nodiscard]] absl::StatusOr<SegmentedFlight> SegmentFlight(
    const LayeredRaster& dem, const ground::EarlierGrounds& previous_day_grounds,
    const PerceptionParams& params, const SegmentOptions& options = {},
    const CancelToken& cancel = {});
[[nodiscard]] absl::Status SegmentFlight(const LayeredRaster& dem,
                                         const ground::EarlierGrounds& previous_day_grounds,
                                         const PerceptionParams& params,
                                         const SegmentOptions& options,
                                         PerceptionWorkspace& workspace, SegmentedFlight& out,
                                         const CancelToken& cancel = {});

// The same model-independent part of a stored flight from its DEM and the ground stored with
// it (SegmentedFlight::ground as its upload computed it): heights above that ground as
// EstimateFlightGround computes them, then clusters, subcluster trees and node features as
// SegmentFlight computes them after its ground step, so that with the upload's ground the
// trees are the upload's. day_ground, ground_source and the history stats stay empty.
// INVALID_ARGUMENT for bad params or a ground of another size; errors of the stages;
// CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::Status SegmentOnGround(const LayeredRaster& dem, const Layer& ground,
                                           const PerceptionParams& params,
                                           const SegmentOptions& options,
                                           PerceptionWorkspace& workspace, SegmentedFlight& out,
                                           const CancelToken& cancel = {});

// Classifier output per node of every tree (parallel to SegmentedFlight::node_features).
using NodePredictions = std::vector<std::vector<classify::Prediction>>;
[[nodiscard]] NodePredictions PredictNodes(const SegmentedFlight& flight,
                                           const classify::ForestClassifier& forest);

// The tree of `flight.trees[i]` as a ScoredTree (no truth) with `predictions[i]`.
[[nodiscard]] classify::ScoredTree ToScoredTree(const segment::SubclusterTree& tree,
                                                std::span<const classify::Prediction> predictions);

// Selected node ids per tree for `mode` (weights used by kWeighted; collapse_noise by
// kWeighted and kUnweighted).
[[nodiscard]] std::vector<std::vector<int>> SelectNodes(const SegmentedFlight& flight,
                                                        const NodePredictions& predictions,
                                                        SelectionMode mode,
                                                        const classify::ClassWeights& weights,
                                                        bool collapse_noise = false);

// Detections of the selected nodes: ids 1..n in tree order, class and confidence (its vote
// share, lowered by the votes for "not one whole object") from the forest, probabilities =
// the class vote shares normalised over the classes, footprint = node cells, box = the bounding box of the node's cells in
// the frame aligned on the points' main eigenvector (world coordinates, length >= width,
// yaw in [-pi, pi]), max height above ground.
[[nodiscard]] std::vector<Detection> MakeDetections(
    const LayeredRaster& dem, const SegmentedFlight& flight, const NodePredictions& predictions,
    const std::vector<std::vector<int>>& selected, const PerceptionParams& params);

// The classification half on a segmented flight: PredictNodes, SelectNodes(params.selection),
// MakeDetections, then the model's calibration on each detection's confidence.
[[nodiscard]] std::vector<Detection> DetectObjects(const LayeredRaster& dem,
                                                  const SegmentedFlight& flight,
                                                  const PerceptionModel& model,
                                                  const PerceptionParams& params);

// A stored flight's detections classified again by another model without segmenting the
// flight again: each detection's footprint keeps its cells, id, box and height; its
// features are computed from `dem` (the flight's layers as uploaded) with heights above
// `ground` (the flight's stored ground, as at upload), then class, confidence and
// probabilities come from `model` as DetectObjects gives them (vote shares without the
// "part" share, the model's calibration on the confidence). The subcluster cut is not
// revisited: a label refers to a detection id, which must keep meaning the same cells
// (digmapd uses it for labelled flights, RedetectFlight for the others).
// INVALID_ARGUMENT when `dem` has no top surface or `ground` is of another size;
// CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::Status ReclassifyDetections(const LayeredRaster& dem, const Layer& ground,
                                                const PerceptionModel& model,
                                                const PerceptionParams& params,
                                                std::span<Detection> detections,
                                                const CancelToken& cancel = {});

// A stored flight detected again by another model: SegmentOnGround on its DEM and stored
// ground (into `segmented`, reusing it and `workspace`), then DetectObjects with `model`:
// the object selection (eq. (1) with the model's weights) is redone, so the detections
// (ids, cells, boxes) are the ones an upload with `model` would have made on that ground.
// Errors of SegmentOnGround.
[[nodiscard]] absl::StatusOr<std::vector<Detection>> RedetectFlight(
    const LayeredRaster& dem, const Layer& ground, const PerceptionModel& model,
    const PerceptionParams& params, PerceptionWorkspace& workspace, SegmentedFlight& segmented,
    const CancelToken& cancel = {});

// The whole chain: SegmentFlight, then DetectObjects.
struct FlightPerception {
  SegmentedFlight segmented;
  std::vector<Detection> detections;
  double seconds_segment = 0.0;   // ground + clusters + trees + features
  double seconds_classify = 0.0;  // forest + selection + detections
};
[[nodiscard]] absl::StatusOr<FlightPerception> PerceiveFlight(
    const LayeredRaster& dem, const ground::EarlierGrounds& previous_day_grounds,
    const PerceptionModel& model, const PerceptionParams& params = {},
    const CancelToken& cancel = {});
// Same, reusing `workspace` and the layers of `out` (for a server that keeps them).
[[nodiscard]] absl::Status PerceiveFlight(const LayeredRaster& dem,
                                          const ground::EarlierGrounds& previous_day_grounds,
                                          const PerceptionModel& model,
                                          const PerceptionParams& params,
                                          PerceptionWorkspace& workspace, FlightPerception& out,
                                          const CancelToken& cancel = {});

// Adapter from the classifier to segment's scorer interface: features of the cells on
// `view`, then the forest's most voted class and its vote share. The view and forest are
// captured by reference and must outlive the scorer.
[[nodiscard]] segment::ClusterScorer MakeClusterScorer(const classify::DemView& view,
                                                       const classify::ForestClassifier& forest,
                                                       const classify::FeatureParams& params = {});

}  // namespace digmap::pipeline
