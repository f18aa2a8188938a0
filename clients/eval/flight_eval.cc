// One flight under a model: metrics, failures, ground error, debug dumps.
#include "clients/eval/flight_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "absl/strings/str_format.h"
#include "core/ground/dem_layers.h"
#include "core/ground/ground.h"

namespace digmap::eval {

void DayResult::Pool(const DayResult& o) {
  metrics.objects.Add(o.metrics.objects);
  metrics.cells.Add(o.metrics.cells);
  strict_objects.Add(o.strict_objects);
  for (int i = 0; i <= kNumObjectClasses; ++i) {
    for (int j = 0; j <= kNumObjectClasses; ++j) metrics.confusion[i][j] += o.metrics.confusion[i][j];
  }
  metrics.failures.Add(o.metrics.failures);
  for (int k = 0; k < kNumObjectClasses; ++k) {
    true_objects[k] += o.true_objects[k];
    reachable[k] += o.reachable[k];
  }
  scores.insert(scores.end(), o.scores.begin(), o.scores.end());
  correct.insert(correct.end(), o.correct.begin(), o.correct.end());
}

std::string Fmt(double v) { return std::isnan(v) ? "  -   " : absl::StrFormat("%.4f", v); }
std::string JsonNum(double v) { return std::isnan(v) ? "null" : absl::StrFormat("%.4f", v); }

// Selection accuracies of one flight under a model.
void SelectionAccuracies(const pl::LabelledFlight& f, const pl::NodePredictions& pred,
                         const digmap::classify::ClassWeights& weights, DayResult* r) {
  const pl::SelectionMode modes[] = {pl::SelectionMode::kWeighted, pl::SelectionMode::kWeighted,
                                     pl::SelectionMode::kUnweighted,
                                     pl::SelectionMode::kNoSubclusters,
                                     pl::SelectionMode::kMaxSubclusters};
  std::vector<std::vector<int>> oracle(f.segmented.trees.size());
  int split = 0;
  for (std::size_t i = 0; i < f.segmented.trees.size(); ++i) {
    oracle[i] = pl::OracleCut(f.segmented.trees[i], f.matches[i]);
    std::sort(oracle[i].begin(), oracle[i].end());
    split += !f.segmented.trees[i].nodes.empty() && !f.segmented.trees[i].nodes[0].children.empty();
  }
  r->split_trees = split;
  for (int m = 0; m < 5; ++m) {
    auto sel = pl::SelectNodes(f.segmented, pred, modes[m], weights, m == 0);
    int correct = 0;
    for (std::size_t i = 0; i < sel.size(); ++i) {
      const auto& tree = f.segmented.trees[i];
      if (tree.nodes.empty() || tree.nodes[0].children.empty()) continue;
      std::sort(sel[i].begin(), sel[i].end());
      correct += sel[i] == oracle[i];
    }
    r->selection[m] = split == 0 ? std::nan("") : static_cast<double>(correct) / split;
  }
}

DayResult EvaluateFlight(const std::string& name, const digmap::LayeredRaster& dem,
                         const pl::LabelledFlight& f, const pl::PerceptionModel& model,
                         const pl::PerceptionParams& params, const digmap::Layer& true_ground) {
  DayResult r;
  r.name = name;
  if (true_ground.size() > 0) r.ground = pl::CompareGround(f.segmented.ground, true_ground);
  const pl::NodePredictions pred = pl::PredictNodes(f.segmented, model.forest);
  const auto selected = pl::SelectNodes(f.segmented, pred, pl::SelectionMode::kWeighted,
                                       model.weights, params.collapse_noise_splits);
  std::vector<digmap::Detection> det = pl::MakeDetections(dem, f.segmented, pred, selected, params);
  for (digmap::Detection& d : det) d.confidence = model.calibration.Apply(d.confidence);
  absl::StatusOr<digmap::ground::DemLayers> dl = digmap::ground::ResolveDemLayers(dem);
  r.metrics = pl::EvaluateDetections(f.segmented.grid, det, f.truth, {},
                                     dl.ok() ? dl->lowest : nullptr, &f.segmented.ground);
  pl::EvalParams strict;
  strict.implicit_noise = false;
  r.strict_objects = pl::EvaluateDetections(f.segmented.grid, det, f.truth, strict).objects;
  SelectionAccuracies(f, pred, model.weights, &r);
  {
    std::vector<char> hit(f.truth.objects.size(), 0);
    for (const auto& tm : f.matches) {
      for (const auto& m : tm) {
        if (m.object >= 0) hit[m.object] = 1;
      }
    }
    for (std::size_t o = 0; o < f.truth.objects.size(); ++o) {
      ++r.true_objects[digmap::ToIndex(f.truth.objects[o].object_class)];
      r.reachable[digmap::ToIndex(f.truth.objects[o].object_class)] += hit[o];
    }
  }
  for (std::size_t i = 0; i < det.size(); ++i) {
    r.scores.push_back(std::clamp(det[i].confidence, 0.0f, 1.0f));
    r.correct.push_back(r.metrics.correct[i]);
  }
  if (std::getenv("DIGMAP_EVAL_GROUND") != nullptr && true_ground.size() > 0) {
    // Ground error by where the ground came from.
    std::fprintf(stderr, "%s ground:", name.c_str());
    for (int src = 0; src < digmap::ground::kNumGroundSources; ++src) {
      digmap::Layer mask(true_ground.rows(), true_ground.cols(), 0.0f);
      for (std::int64_t i = 0; i < mask.size(); ++i) {
        mask.data()[i] = f.segmented.ground_source[static_cast<std::size_t>(i)] == src ? 1.0f : 0.0f;
      }
      const pl::GroundError e = pl::CompareGround(f.segmented.ground, true_ground, &mask);
      std::fprintf(stderr, " %s n=%lld rmse=%.3f bias=%.3f p95=%.3f |", 
                   digmap::ground::GroundSourceName(static_cast<digmap::ground::GroundSource>(src)),
                   static_cast<long long>(e.cells), e.rmse, e.bias, e.p95_abs);
    }
    std::fprintf(stderr, " bumps %lld refused %lld accepted-rise %lld\n",
                 static_cast<long long>(f.segmented.ground_bump_cells),
                 static_cast<long long>(f.segmented.ground_history.refused_cells),
                 static_cast<long long>(f.segmented.ground_history.accepted_rise_cells));
  }
  if (std::getenv("DIGMAP_EVAL_FRAGMENTS") != nullptr) {
    // Unmatched detections lying mostly on one true object: sizes and classes.
    std::vector<std::int32_t> owner(static_cast<std::size_t>(f.segmented.grid.num_cells()), -1);
    for (std::size_t o = 0; o < f.truth.objects.size(); ++o)
      for (digmap::CellIndex c : f.truth.objects[o].cells) owner[f.segmented.grid.LinearIndex(c)] = static_cast<std::int32_t>(o);
    for (const auto& d : det) {
      std::map<int, int> inter;
      for (digmap::CellIndex c : d.footprint.cells) {
        const int o = owner[f.segmented.grid.LinearIndex(c)];
        if (o >= 0) ++inter[o];
      }
      int best = -1, bn = 0;
      for (auto [o, k] : inter) if (k > bn) { bn = k; best = o; }
      if (best < 0 || 2 * bn < static_cast<int>(d.footprint.cells.size())) continue;
      const double iou = static_cast<double>(bn) / (d.footprint.cells.size() + f.truth.objects[best].cells.size() - bn);
      if (iou >= 0.5) continue;
      std::fprintf(stderr, "%s fragment %zu cells (%s %.2f) of %s with %zu cells, iou %.2f h %.2f\n", name.c_str(),
                   d.footprint.cells.size(), std::string(digmap::ObjectClassName(d.object_class)).c_str(), d.confidence,
                   std::string(digmap::ObjectClassName(f.truth.objects[best].object_class)).c_str(),
                   f.truth.objects[best].cells.size(), iou, d.max_height);
    }
  }
  if (std::getenv("DIGMAP_EVAL_SPECKS") != nullptr) {
    // Detections with no cell on or beside a true footprint: size, height, ground sources.
    std::vector<char> near(static_cast<std::size_t>(f.segmented.grid.num_cells()), 0);
    for (const auto& o : f.truth.objects) {
      for (digmap::CellIndex c : o.cells) {
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            const digmap::CellIndex n{c.row + dr, c.col + dc};
            if (f.segmented.grid.Contains(n)) near[f.segmented.grid.LinearIndex(n)] = 1;
          }
      }
    }
    for (const auto& d : det) {
      bool any = false;
      std::array<int, 5> src{};
      for (digmap::CellIndex c : d.footprint.cells) {
        const auto i = f.segmented.grid.LinearIndex(c);
        any = any || near[i];
        ++src[f.segmented.ground_source[i]];
      }
      if (any) continue;
      const digmap::CellIndex c0 = d.footprint.cells[0];
      std::fprintf(stderr, "%s speck at (%d,%d) cells %zu h %.2f class %s src obs %d earlier %d plane %d near %d\n",
                   name.c_str(), c0.row, c0.col, d.footprint.cells.size(), d.max_height,
                   std::string(digmap::ObjectClassName(d.object_class)).c_str(), src[1], src[2],
                   src[3], src[4]);
    }
  }
  if (std::getenv("DIGMAP_EVAL_DEBUG") != nullptr) {
    // Which true objects some tree node matches at all (segmentation recall per class).
    std::array<int, kNumObjectClasses> total{}, reachable{};
    std::vector<char> hit(f.truth.objects.size(), 0);
    for (const auto& tm : f.matches) {
      for (const auto& m : tm) {
        if (m.object >= 0) hit[m.object] = 1;
      }
    }
    for (std::size_t o = 0; o < f.truth.objects.size(); ++o) {
      ++total[digmap::ToIndex(f.truth.objects[o].object_class)];
      reachable[digmap::ToIndex(f.truth.objects[o].object_class)] += hit[o];
    }
    std::fprintf(stderr, "%s reachable:", name.c_str());
    for (int k = 0; k < kNumObjectClasses; ++k) std::fprintf(stderr, " %d/%d", reachable[k], total[k]);
    // Wrong selections: oracle vs chosen, with classes.
    for (std::size_t i = 0; i < selected.size(); ++i) {
      auto o = pl::OracleCut(f.segmented.trees[i], f.matches[i]);
      auto s = selected[i];
      std::sort(o.begin(), o.end());
      std::sort(s.begin(), s.end());
      if (o == s) continue;
      std::fprintf(stderr, "\n  tree %zu (%zu nodes): oracle", i, f.segmented.trees[i].nodes.size());
      for (int n : o) std::fprintf(stderr, " %d:%s/%.2f", n, std::string(digmap::ObjectClassName(pred[i][n].object_class)).c_str(), pred[i][n].confidence);
      std::fprintf(stderr, " chosen");
      for (int n : s) std::fprintf(stderr, " %d:%s/%.2f", n, std::string(digmap::ObjectClassName(pred[i][n].object_class)).c_str(), pred[i][n].confidence);
    }
    std::fprintf(stderr, "\n");
  }
  return r;
}


}  // namespace digmap::eval
