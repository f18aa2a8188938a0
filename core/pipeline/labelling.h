// What to label next: a flight's unlabelled detections ranked by how unsure the model is of
// them (docs/models.md).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/common/object_class.h"
#include "core/objects/detection.h"

namespace digmap::pipeline {

// One unlabelled detection and the uncertainty of its class. The shares are the forest's
// class vote shares (Detection::probabilities: the votes for each class over the votes for
// any class).
struct LabellingCandidate {
  std::int64_t flight_id = 0;
  std::int64_t detection_id = 0;
  ObjectClass object_class = ObjectClass::kNoise;  // the most voted class
  ObjectClass runner_up = ObjectClass::kNoise;     // the second
  double top_share = 0.0;
  double second_share = 0.0;
  double margin = 0.0;        // top_share - second_share, in [0, 1]: small = unsure
  double vote_entropy = 0.0;  // entropy of the shares / log(7), in [0, 1]: the trees disagree
  // The chance that a label corrects the class the training would take for it
  // (1 - top_share): summed over a list, the expected number of corrected training objects.
  double expected_gain = 0.0;
  int num_cells = 0;
};

// The detections of `flight_id` whose id is not in `labelled`, most uncertain first:
// smallest margin, then largest vote entropy, then largest expected gain, then smallest id.
[[nodiscard]] std::vector<LabellingCandidate> RankForLabelling(
    std::int64_t flight_id, std::span<const Detection> detections,
    std::span<const std::int64_t> labelled);

// The order RankForLabelling uses, for lists merged from several flights (then flight id).
[[nodiscard]] bool LabelBefore(const LabellingCandidate& a, const LabellingCandidate& b);

}  // namespace digmap::pipeline
