// Ranking detections for labelling.
#include "core/pipeline/labelling.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

namespace digmap::pipeline {

bool LabelBefore(const LabellingCandidate& a, const LabellingCandidate& b) {
  if (a.margin != b.margin) return a.margin < b.margin;
  if (a.vote_entropy != b.vote_entropy) return a.vote_entropy > b.vote_entropy;
  if (a.expected_gain != b.expected_gain) return a.expected_gain > b.expected_gain;
  if (a.flight_id != b.flight_id) return a.flight_id < b.flight_id;
  return a.detection_id < b.detection_id;
}

std::vector<LabellingCandidate> RankForLabelling(std::int64_t flight_id,
                                                 std::span<const Detection> detections,
                                                 std::span<const std::int64_t> labelled) {
  const std::set<std::int64_t> done(labelled.begin(), labelled.end());
  std::vector<LabellingCandidate> out;
  for (const Detection& d : detections) {
    if (done.count(d.id)) continue;
    // The class shares, normalised (a detection without votes has none: all 0).
    std::array<double, kNumObjectClasses> p{};
    double sum = 0.0;
    for (int k = 0; k < kNumObjectClasses; ++k) {
      p[k] = std::max(0.0f, d.probabilities[k]);
      sum += p[k];
    }
    for (double& v : p) v = sum > 0 ? v / sum : 0.0;
    int first = 0;
    for (int k = 1; k < kNumObjectClasses; ++k) first = p[k] > p[first] ? k : first;
    int second = first == 0 ? 1 : 0;
    for (int k = 0; k < kNumObjectClasses; ++k) {
      if (k != first && p[k] > p[second]) second = k;
    }
    double entropy = 0.0;
    for (double v : p) entropy -= v > 0 ? v * std::log(v) : 0.0;
    LabellingCandidate c;
    c.flight_id = flight_id;
    c.detection_id = d.id;
    c.num_cells = static_cast<int>(d.footprint.cells.size());
    c.object_class = *ObjectClassFromInt(first);
    c.runner_up = *ObjectClassFromInt(second);
    c.top_share = p[first];
    c.second_share = p[second];
    c.margin = c.top_share - c.second_share;
    c.vote_entropy = entropy / std::log(static_cast<double>(kNumObjectClasses));
    c.expected_gain = 1.0 - c.top_share;
    out.push_back(c);
  }
  std::sort(out.begin(), out.end(), LabelBefore);
  return out;
}

}  // namespace digmap::pipeline
