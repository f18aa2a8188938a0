// Ground-truth matching and the paper's metrics: object- and cell-level IoU per class, the
// confusion matrix and subcluster selection accuracy (docs/evaluation.md defines them).
#pragma once

#include <array>
#include <span>
#include <vector>

#include "core/classify/class_weights.h"
#include "core/classify/features.h"
#include "core/classify/forest.h"
#include "core/common/object_class.h"
#include "core/objects/detection.h"
#include "core/pipeline/perception.h"

namespace digmap::pipeline {

// One true object: its class and its visible footprint (the cells where it stands more
// than the object threshold above the true ground).
struct LabelledObject {
  ObjectClass object_class = ObjectClass::kNoise;
  std::vector<CellIndex> cells;
  // An operator's area label: training also takes the object's own features (computed on
  // its cells like any node's), since no tree node may match it (a missed, merged or split
  // object).
  bool sample = false;
};
struct FlightTruth {
  std::vector<LabelledObject> objects;
};

struct EvalParams {
  double match_iou = 0.5;  // a node / detection matches a true object at IoU >= this
  // An unmatched detection with most of its cells off every true footprint is matched to an
  // implicit true noise object (the paper hand-labels every segment; spurious ones are
  // "noise/other"). false = strict: every unmatched detection is a false positive.
  bool implicit_noise = true;
};

// Best-matching true object of every node of every tree (-1: IoU below match_iou).
struct NodeMatch {
  int object = -1;
  double iou = 0.0;
  bool touches_truth = false;  // some cell of the node is in a true object's footprint
};
using NodeMatches = std::vector<std::vector<NodeMatch>>;
[[nodiscard]] NodeMatches MatchNodes(const SegmentedFlight& flight, const FlightTruth& truth,
                                     const EvalParams& params = {});

// The labelled best cut of a tree: maximises the number of matched nodes, preferring a
// parent to its children on ties (so a tree without matches keeps its root).
[[nodiscard]] std::vector<int> OracleCut(const segment::SubclusterTree& tree,
                                         std::span<const NodeMatch> matches);

// What becomes of the candidate segments that are not one whole object.
enum class FragmentLabel {
  kSkip,   // not trained on
  kNoise,  // trained as noise (feature version 1's models)
  kPart,   // trained as classify::kPartLabel (default): noise stays the real noise objects
};

// Training samples of a flight (labels 0..classify::kNumLabels-1): every node matched to a
// true object (its class) and every root that touches no true object (noise); per
// `fragments` also every other node whose best IoU with a true object is below
// `fragment_max_iou` (parts of objects and merges of several) so that the classifier and the
// class weights learn to reject wrong subclusters; nodes in between are ambiguous and left
// out.
void AppendTrainingSamples(const SegmentedFlight& flight, const FlightTruth& truth,
                           const NodeMatches& matches,
                           std::vector<classify::FeatureVector>& features,
                           std::vector<int>& labels,
                           FragmentLabel fragments = FragmentLabel::kPart,
                           double fragment_max_iou = 0.5);

// Trees with at least one split, with predictions and the oracle cut as truth (for
// FitClassWeights and SelectionAccuracy).
[[nodiscard]] std::vector<classify::ScoredTree> ScoredTreesWithTruth(
    const SegmentedFlight& flight, const NodePredictions& predictions,
    const NodeMatches& matches);

// Per-class counts and the derived IoU. Index kNumObjectClasses in the confusion matrix is
// "none": a true object without a matching detection (column) or a detection without a
// matching true object (row is "none").
struct ClassCounts {
  std::array<std::int64_t, kNumObjectClasses> tp{}, fp{}, fn{};
  // IoU_c = tp / (tp + fp + fn); NaN when the class appears in neither.
  [[nodiscard]] std::array<double, kNumObjectClasses> Iou() const;
  // Mean over the classes with a defined IoU.
  [[nodiscard]] double MeanIou() const;
  void Add(const ClassCounts& other);
};
using ConfusionMatrix =
    std::array<std::array<std::int64_t, kNumObjectClasses + 1>, kNumObjectClasses + 1>;

// Failure modes that the IoU averages hide (docs/evaluation.md).
struct FailureCounts {
  std::int64_t true_objects = 0;   // true objects of the six classes other than noise
  std::int64_t true_to_noise = 0;  // of those, matched to a detection classified noise
  std::int64_t detections = 0;
  // Unmatched detections (IoU < match_iou with every true object) with at least half of
  // their cells on true footprints: most of those cells on one object = a fragment of it,
  // else a merge of several.
  std::int64_t fragments = 0;
  std::int64_t merges = 0;
  // Detections with no cell on or beside (8-neighbourhood) any true footprint, split by what
  // raised them: specks stand on ground error (their cells' lowest values are themselves
  // more than the object threshold above the ground: a bare surface read as an object);
  // spikes are lone high returns above a cell's own ground return (birds, multipath, thin
  // poles the truth does not list), which the paper keeps as noise. Without the lowest
  // surface (EvaluateDetections' `lowest`), all of them count as specks.
  std::int64_t specks = 0;
  std::int64_t spikes = 0;
  void Add(const FailureCounts& other);
};

struct FlightMetrics {
  ClassCounts objects;    // object level, one-to-one matches at IoU >= match_iou
  ClassCounts cells;      // cell level
  ConfusionMatrix confusion{};  // [true class][predicted class], object level
  FailureCounts failures;
  // Per detection (in the order given): 1 when it is a true positive of its class (matched
  // to a true object of that class, or an implicit noise object when predicted noise).
  std::vector<std::uint8_t> correct;
};

// Ground estimate against the true ground over the cells where both are valid (and `mask`,
// when given, is non-zero and not NaN).
struct GroundError {
  std::int64_t cells = 0;
  double rmse = 0.0;      // [m]
  double bias = 0.0;      // mean of estimate - truth [m]
  double p95_abs = 0.0;   // 95th percentile of |estimate - truth| [m]
  double max_abs = 0.0;   // [m]
};
[[nodiscard]] GroundError CompareGround(const Layer& estimate, const Layer& truth,
                                        const Layer* mask = nullptr);

// Object level: detections and true objects are matched one-to-one, greedily by
// descending footprint IoU, pairs below match_iou never; a matched pair of equal class is a
// TP of that class; a matched pair of different classes is an FN of the true and an FP of the
// predicted class; unmatched true objects are FNs; an unmatched detection is, with
// implicit_noise, matched to an implicit noise object when fewer than half its cells lie
// on true footprints (TP noise if predicted noise, else FN noise + FP of its class), and
// otherwise (or always when strict) an FP of its class.
// Cell level: each cell's predicted class (from the detection covering it) against its
// true class (from the true object's footprint, or noise on an implicit noise object):
// per class intersection (tp), predicted only (fp), true only (fn).
// `lowest` and `ground` (the DEM's lowest surface and the ground heights are measured from),
// when given, split stray detections into specks and spikes (FailureCounts).
[[nodiscard]] FlightMetrics EvaluateDetections(const SiteGrid& grid,
                                               std::span<const Detection> detections,
                                               const FlightTruth& truth,
                                               const EvalParams& params = {},
                                               const Layer* lowest = nullptr,
                                               const Layer* ground = nullptr);

}  // namespace digmap::pipeline
