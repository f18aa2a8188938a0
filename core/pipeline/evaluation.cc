// Ground-truth matching, oracle cuts, training samples and the per-class metrics.
#include "core/pipeline/evaluation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace digmap::pipeline {
namespace {

// Object id per cell (-1 none); the last object wins where footprints overlap.
std::vector<std::int32_t> ObjectIdRaster(const SiteGrid& grid, const FlightTruth& truth,
                                         std::vector<std::int64_t>* sizes) {
  std::vector<std::int32_t> ids(static_cast<std::size_t>(grid.num_cells()), -1);
  sizes->assign(truth.objects.size(), 0);
  for (std::size_t o = 0; o < truth.objects.size(); ++o) {
    for (CellIndex c : truth.objects[o].cells) {
      if (!grid.Contains(c)) continue;
      std::int32_t& id = ids[grid.LinearIndex(c)];
      if (id >= 0) --(*sizes)[id];
      id = static_cast<std::int32_t>(o);
      ++(*sizes)[o];
    }
  }
  return ids;
}

NodeMatch BestMatch(const SiteGrid& grid, std::span<const CellIndex> cells,
                    const std::vector<std::int32_t>& ids,
                    const std::vector<std::int64_t>& sizes, double min_iou) {
  std::unordered_map<std::int32_t, std::int64_t> inter;
  for (CellIndex c : cells) {
    if (!grid.Contains(c)) continue;
    const std::int32_t id = ids[grid.LinearIndex(c)];
    if (id >= 0) ++inter[id];
  }
  NodeMatch m;
  m.touches_truth = !inter.empty();
  for (auto [id, n] : inter) {
    const double iou = static_cast<double>(n) /
                       static_cast<double>(static_cast<std::int64_t>(cells.size()) + sizes[id] - n);
    if (iou > m.iou) {
      m.iou = iou;
      m.object = id;
    }
  }
  if (m.iou < min_iou) m.object = -1;
  return m;
}

// Returns the number of matched nodes of the best cut of `node`'s subtree; keep[n] = 1 when
// n itself is chosen in that cut.
int OracleValue(const segment::SubclusterTree& tree, std::span<const NodeMatch> matches,
                int node, std::vector<char>& keep) {
  const int own = (static_cast<std::size_t>(node) < matches.size() && matches[node].object >= 0);
  const auto& ch = tree.nodes[node].children;
  if (ch.empty()) {
    keep[node] = 1;
    return own;
  }
  int sum = 0;
  for (int c : ch) sum += OracleValue(tree, matches, c, keep);
  keep[node] = own >= sum;
  return std::max(own, sum);
}

void CollectKept(const segment::SubclusterTree& tree, int node, const std::vector<char>& keep,
                 std::vector<int>& out) {
  if (keep[node]) {
    out.push_back(node);
    return;
  }
  for (int c : tree.nodes[node].children) CollectKept(tree, c, keep, out);
}

}  // namespace

NodeMatches MatchNodes(const SegmentedFlight& flight, const FlightTruth& truth,
                       const EvalParams& params) {
  std::vector<std::int64_t> sizes;
  const std::vector<std::int32_t> ids = ObjectIdRaster(flight.grid, truth, &sizes);
  NodeMatches out(flight.trees.size());
  for (std::size_t i = 0; i < flight.trees.size(); ++i) {
    for (const segment::SubclusterNode& n : flight.trees[i].nodes) {
      out[i].push_back(BestMatch(flight.grid, n.cells, ids, sizes, params.match_iou));
    }
  }
  return out;
}

std::vector<int> OracleCut(const segment::SubclusterTree& tree,
                           std::span<const NodeMatch> matches) {
  if (tree.nodes.empty()) return {};
  std::vector<char> keep(tree.nodes.size(), 0);
  OracleValue(tree, matches, 0, keep);
  std::vector<int> out;
  CollectKept(tree, 0, keep, out);
  return out;
}

void AppendTrainingSamples(const SegmentedFlight& flight, const FlightTruth& truth,
                           const NodeMatches& matches,
                           std::vector<classify::FeatureVector>& features,
                           std::vector<int>& labels, FragmentLabel fragments,
                           double fragment_max_iou) {
  constexpr int kNoise = ToIndex(ObjectClass::kNoise);
  for (std::size_t i = 0; i < flight.trees.size(); ++i) {
    for (std::size_t n = 0; n < flight.trees[i].nodes.size(); ++n) {
      const NodeMatch& m = matches[i][n];
      if (m.object >= 0) {
        features.push_back(flight.node_features[i][n]);
        labels.push_back(ToIndex(truth.objects[m.object].object_class));
      } else if (n == 0 && !m.touches_truth) {
        features.push_back(flight.node_features[i][n]);
        labels.push_back(kNoise);
      } else if (fragments != FragmentLabel::kSkip && m.iou < fragment_max_iou) {
        features.push_back(flight.node_features[i][n]);
        labels.push_back(fragments == FragmentLabel::kPart ? classify::kPartLabel : kNoise);
      }
    }
  }
}

std::vector<classify::ScoredTree> ScoredTreesWithTruth(const SegmentedFlight& flight,
                                                       const NodePredictions& predictions,
                                                       const NodeMatches& matches) {
  std::vector<classify::ScoredTree> out;
  for (std::size_t i = 0; i < flight.trees.size(); ++i) {
    const segment::SubclusterTree& tree = flight.trees[i];
    if (tree.nodes.empty() || tree.nodes[0].children.empty()) continue;
    classify::ScoredTree t = ToScoredTree(tree, predictions[i]);
    t.truth = OracleCut(tree, matches[i]);
    out.push_back(std::move(t));
  }
  return out;
}

std::array<double, kNumObjectClasses> ClassCounts::Iou() const {
  std::array<double, kNumObjectClasses> out;
  for (int k = 0; k < kNumObjectClasses; ++k) {
    const std::int64_t d = tp[k] + fp[k] + fn[k];
    out[k] = d == 0 ? std::numeric_limits<double>::quiet_NaN()
                    : static_cast<double>(tp[k]) / static_cast<double>(d);
  }
  return out;
}

double ClassCounts::MeanIou() const {
  double s = 0;
  int n = 0;
  for (double v : Iou()) {
    if (std::isnan(v)) continue;
    s += v;
    ++n;
  }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : s / n;
}

void ClassCounts::Add(const ClassCounts& o) {
  for (int k = 0; k < kNumObjectClasses; ++k) {
    tp[k] += o.tp[k];
    fp[k] += o.fp[k];
    fn[k] += o.fn[k];
  }
}

void FailureCounts::Add(const FailureCounts& o) {
  true_objects += o.true_objects;
  true_to_noise += o.true_to_noise;
  detections += o.detections;
  fragments += o.fragments;
  merges += o.merges;
  specks += o.specks;
  spikes += o.spikes;
}

GroundError CompareGround(const Layer& estimate, const Layer& truth, const Layer* mask) {
  GroundError e;
  if (estimate.rows() != truth.rows() || estimate.cols() != truth.cols()) return e;
  if (mask != nullptr && (mask->rows() != truth.rows() || mask->cols() != truth.cols())) return e;
  std::vector<float> abs_err;
  double sum = 0, sum2 = 0;
  for (std::int64_t i = 0; i < truth.size(); ++i) {
    const float a = estimate.data()[i], b = truth.data()[i];
    if (IsMissing(a) || IsMissing(b)) continue;
    if (mask != nullptr && (IsMissing(mask->data()[i]) || mask->data()[i] == 0.0f)) continue;
    const double d = static_cast<double>(a) - b;
    sum += d;
    sum2 += d * d;
    abs_err.push_back(static_cast<float>(std::abs(d)));
  }
  e.cells = static_cast<std::int64_t>(abs_err.size());
  if (e.cells == 0) return e;
  e.rmse = std::sqrt(sum2 / e.cells);
  e.bias = sum / e.cells;
  const std::size_t k = static_cast<std::size_t>(0.95 * (abs_err.size() - 1));
  std::nth_element(abs_err.begin(), abs_err.begin() + static_cast<std::ptrdiff_t>(k), abs_err.end());
  e.p95_abs = abs_err[k];
  e.max_abs = *std::max_element(abs_err.begin(), abs_err.end());
  return e;
}

FlightMetrics EvaluateDetections(const SiteGrid& grid, std::span<const Detection> detections,
                                 const FlightTruth& truth, const EvalParams& params,
                                 const Layer* lowest, const Layer* ground) {
  FlightMetrics m;
  std::vector<std::int64_t> sizes;
  const std::vector<std::int32_t> ids = ObjectIdRaster(grid, truth, &sizes);

  // Object level: candidate pairs, greedy by IoU.
  struct Pair {
    double iou;
    int det, obj;
  };
  std::vector<Pair> pairs;
  for (std::size_t d = 0; d < detections.size(); ++d) {
    std::unordered_map<std::int32_t, std::int64_t> inter;
    for (CellIndex c : detections[d].footprint.cells) {
      if (!grid.Contains(c)) continue;
      const std::int32_t id = ids[grid.LinearIndex(c)];
      if (id >= 0) ++inter[id];
    }
    for (auto [id, n] : inter) {
      const double iou =
          static_cast<double>(n) /
          static_cast<double>(static_cast<std::int64_t>(detections[d].footprint.size()) +
                              sizes[id] - n);
      if (iou >= params.match_iou) pairs.push_back({iou, static_cast<int>(d), id});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    return a.iou != b.iou ? a.iou > b.iou : (a.det != b.det ? a.det < b.det : a.obj < b.obj);
  });
  std::vector<int> det_match(detections.size(), -1), obj_match(truth.objects.size(), -1);
  for (const Pair& p : pairs) {
    if (det_match[p.det] >= 0 || obj_match[p.obj] >= 0) continue;
    det_match[p.det] = p.obj;
    obj_match[p.obj] = p.det;
  }
  constexpr int kNone = kNumObjectClasses;
  m.correct.assign(detections.size(), 0);
  for (std::size_t o = 0; o < truth.objects.size(); ++o) {
    if (sizes[o] == 0) continue;  // fully covered by another object or outside: ignored
    const int tc = ToIndex(truth.objects[o].object_class);
    if (obj_match[o] < 0) {
      ++m.objects.fn[tc];
      ++m.confusion[tc][kNone];
      continue;
    }
    const int pc = ToIndex(detections[obj_match[o]].object_class);
    ++m.confusion[tc][pc];
    if (pc == tc) {
      ++m.objects.tp[tc];
      m.correct[obj_match[o]] = 1;
    } else {
      ++m.objects.fn[tc];
      ++m.objects.fp[pc];
    }
  }
  // Unmatched detections: mostly off every true footprint = an implicit noise object (the
  // paper labels every extracted segment, spurious ones as noise); else spurious.
  std::vector<char> implicit_noise(detections.size(), 0);
  for (std::size_t d = 0; d < detections.size(); ++d) {
    if (det_match[d] >= 0) continue;
    const int pc = ToIndex(detections[d].object_class);
    std::int64_t on_truth = 0;
    for (CellIndex c : detections[d].footprint.cells) {
      on_truth += grid.Contains(c) && ids[grid.LinearIndex(c)] >= 0;
    }
    if (params.implicit_noise &&
        2 * on_truth < static_cast<std::int64_t>(detections[d].footprint.size())) {
      implicit_noise[d] = 1;
      constexpr int kN = ToIndex(ObjectClass::kNoise);
      ++m.confusion[kN][pc];
      if (pc == kN) {
        ++m.objects.tp[kN];
        m.correct[d] = 1;
      } else {
        ++m.objects.fn[kN];
        ++m.objects.fp[pc];
      }
      continue;
    }
    ++m.objects.fp[pc];
    ++m.confusion[kNone][pc];
  }

  // Failure modes.
  FailureCounts& f = m.failures;
  f.detections = static_cast<std::int64_t>(detections.size());
  for (std::size_t o = 0; o < truth.objects.size(); ++o) {
    if (sizes[o] == 0 || truth.objects[o].object_class == ObjectClass::kNoise) continue;
    ++f.true_objects;
    if (obj_match[o] >= 0 && detections[obj_match[o]].object_class == ObjectClass::kNoise) {
      ++f.true_to_noise;
    }
  }
  for (std::size_t d = 0; d < detections.size(); ++d) {
    if (det_match[d] >= 0) continue;
    std::unordered_map<std::int32_t, std::int64_t> inter;
    bool near_truth = false;
    for (CellIndex c : detections[d].footprint.cells) {
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          const CellIndex n{c.row + dr, c.col + dc};
          if (!grid.Contains(n)) continue;
          const std::int32_t id = ids[grid.LinearIndex(n)];
          if (id < 0) continue;
          near_truth = true;
          if (dr == 0 && dc == 0) ++inter[id];
        }
      }
    }
    if (!near_truth) {
      // Ground error when most cells' own lowest value stands above the object threshold.
      std::int64_t raised = 0, known = 0;
      for (CellIndex c : detections[d].footprint.cells) {
        if (lowest == nullptr || ground == nullptr || !grid.Contains(c)) continue;
        const float lo = lowest->ValueOr(c, kMissing), g = ground->ValueOr(c, kMissing);
        if (IsMissing(lo) || IsMissing(g)) continue;
        ++known;
        raised += lo - g > 0.5f;
      }
      if (lowest != nullptr && ground != nullptr && 2 * raised <= known && known > 0) {
        ++f.spikes;
      } else {
        ++f.specks;
      }
      continue;
    }
    std::int64_t on = 0, best = 0;
    for (auto [id, n] : inter) {
      on += n;
      best = std::max(best, n);
    }
    const auto size = static_cast<std::int64_t>(detections[d].footprint.size());
    if (2 * on < size) continue;  // mostly off the truth: beside an object (halo), not a part
    if (2 * best >= on) {
      ++f.fragments;
    } else {
      ++f.merges;
    }
  }

  // Cell level.
  std::vector<std::int8_t> pred(static_cast<std::size_t>(grid.num_cells()), -1);
  std::vector<std::int8_t> noise_truth(static_cast<std::size_t>(grid.num_cells()), 0);
  for (std::size_t d = 0; d < detections.size(); ++d) {
    for (CellIndex c : detections[d].footprint.cells) {
      if (!grid.Contains(c)) continue;
      pred[grid.LinearIndex(c)] = static_cast<std::int8_t>(ToIndex(detections[d].object_class));
      if (implicit_noise[d]) noise_truth[grid.LinearIndex(c)] = 1;
    }
  }
  for (std::size_t i = 0; i < pred.size(); ++i) {
    const int p = pred[i];
    const int t = ids[i] >= 0     ? ToIndex(truth.objects[ids[i]].object_class)
                  : noise_truth[i] ? ToIndex(ObjectClass::kNoise)
                                   : -1;
    if (p < 0 && t < 0) continue;
    if (p == t) {
      ++m.cells.tp[p];
      continue;
    }
    if (p >= 0) ++m.cells.fp[p];
    if (t >= 0) ++m.cells.fn[t];
  }
  return m;
}

}  // namespace digmap::pipeline
