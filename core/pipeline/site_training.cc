// Site training protocols.
#include "core/pipeline/site_training.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/common/surface_class.h"
#include "core/ground/dem_layers.h"
#include "core/pipeline/surface_training.h"

namespace digmap::pipeline {

namespace {

// Whether segments ab and cd share a point (collinear overlaps included).
bool SegmentsTouch(WorldPoint a, WorldPoint b, WorldPoint c, WorldPoint d) {
  auto cross = [](WorldPoint o, WorldPoint p, WorldPoint q) {
    return (p.x - o.x) * (q.y - o.y) - (p.y - o.y) * (q.x - o.x);
  };
  auto sign = [](double v) { return (v > 0) - (v < 0); };
  auto on = [](WorldPoint p, WorldPoint q, WorldPoint r) {  // r on pq, given collinear
    return std::min(p.x, q.x) <= r.x && r.x <= std::max(p.x, q.x) && std::min(p.y, q.y) <= r.y &&
           r.y <= std::max(p.y, q.y);
  };
  const int d1 = sign(cross(c, d, a)), d2 = sign(cross(c, d, b));
  const int d3 = sign(cross(a, b, c)), d4 = sign(cross(a, b, d));
  if (d1 * d2 < 0 && d3 * d4 < 0) return true;
  return (d1 == 0 && on(c, d, a)) || (d2 == 0 && on(c, d, b)) || (d3 == 0 && on(a, b, c)) ||
         (d4 == 0 && on(a, b, d));
}

}  // namespace

absl::Status ValidateAreaPolygon(const SiteGrid& grid, const Polygon& area) {
  const std::size_t n = area.size();
  if (n < 3 || n > static_cast<std::size_t>(kMaxAreaLabelVertices)) {
    return absl::InvalidArgumentError(absl::StrCat("an area label needs 3 to ",
                                                   kMaxAreaLabelVertices, " vertices; got ", n));
  }
  const double x1 = grid.origin_x + grid.cols * grid.cell_size;
  const double y1 = grid.origin_y + grid.rows * grid.cell_size;
  for (std::size_t i = 0; i < n; ++i) {
    const WorldPoint p = area[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      return absl::InvalidArgumentError(absl::StrCat("area vertex ", i, " is not finite"));
    }
    if (p.x < grid.origin_x || p.x > x1 || p.y < grid.origin_y || p.y > y1) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "area vertex %d (%.3f, %.3f) is outside the site [%.3f, %.3f] x [%.3f, %.3f]", i, p.x,
          p.y, grid.origin_x, x1, grid.origin_y, y1));
    }
    const WorldPoint q = area[(i + 1) % n];
    if (p.x == q.x && p.y == q.y) {
      return absl::InvalidArgumentError(absl::StrCat("area vertices ", i, " and ", (i + 1) % n,
                                                     " are the same point"));
    }
  }
  // Every pair of edges that are not neighbours must not touch; neighbours share only
  // their common vertex (no fold back).
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const bool adjacent = j == i + 1 || (i == 0 && j == n - 1);
      const WorldPoint a = area[i], b = area[(i + 1) % n];
      const WorldPoint c = area[j], d = area[(j + 1) % n];
      if (adjacent) {
        // Collinear and pointing back over each other.
        const WorldPoint shared = j == i + 1 ? b : a;
        const WorldPoint p = j == i + 1 ? a : b, q = j == i + 1 ? d : c;
        const double cross = (p.x - shared.x) * (q.y - shared.y) - (p.y - shared.y) * (q.x - shared.x);
        const double dot = (p.x - shared.x) * (q.x - shared.x) + (p.y - shared.y) * (q.y - shared.y);
        if (cross == 0 && dot > 0) {
          return absl::InvalidArgumentError(
              absl::StrCat("area edges ", i, " and ", j, " fold back over each other"));
        }
        continue;
      }
      if (SegmentsTouch(a, b, c, d)) {
        return absl::InvalidArgumentError(
            absl::StrCat("area polygon intersects itself (edges ", i, " and ", j, ")"));
      }
    }
  }
  if (std::abs(SignedArea(area)) < 1e-6) {
    return absl::InvalidArgumentError("area polygon has no area");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<CellIndex>> AreaObjectCells(const LayeredRaster& dem,
                                                       const Layer& ground,
                                                       const Polygon& area) {
  DIGMAP_ASSIGN_OR_RETURN(const ground::DemLayers layers, ground::ResolveDemLayers(dem));
  const SiteGrid& grid = dem.grid();
  if (ground.rows() != grid.rows || ground.cols() != grid.cols) {
    return absl::InvalidArgumentError("the flight's ground is of another size than its DEM");
  }
  std::vector<CellIndex> cells;
  const float* top = layers.top->data();
  const float* g = ground.data();
  ForEachCellInPolygon(grid, area, [&](std::int64_t i) {
    const float h = top[i] - g[i];
    if (!IsMissing(top[i]) && !IsMissing(g[i]) && h > kAreaObjectMinHeight) {
      cells.push_back(grid.FromLinear(i));
    }
  });
  return cells;
}

absl::StatusOr<std::vector<LabelledObject>> AreaObjects(const LayeredRaster& dem,
                                                        const Layer& ground,
                                                        std::span<const AreaLabel> areas) {
  std::vector<LabelledObject> out(areas.size());
  std::set<std::int64_t> taken;
  const SiteGrid& grid = dem.grid();
  for (std::size_t k = areas.size(); k-- > 0;) {  // the later label takes shared cells
    DIGMAP_ASSIGN_OR_RETURN(std::vector<CellIndex> cells,
                            AreaObjectCells(dem, ground, areas[k].area));
    out[k].object_class = areas[k].object_class;
    out[k].sample = true;
    for (CellIndex c : cells) {
      if (taken.insert(grid.LinearIndex(c)).second) out[k].cells.push_back(c);
    }
  }
  return out;
}

std::vector<std::int64_t> DetectionsReplacedBy(std::span<const Detection> detections,
                                               const LabelledObject& area) {
  std::set<std::pair<int, int>> in_area;
  for (CellIndex c : area.cells) in_area.insert({c.row, c.col});
  std::vector<std::int64_t> out;
  for (const Detection& d : detections) {
    std::size_t inside = 0;
    for (CellIndex c : d.footprint.cells) inside += in_area.count({c.row, c.col});
    if (!d.footprint.cells.empty() && 2 * inside > d.footprint.cells.size()) out.push_back(d.id);
  }
  return out;
}

FlightTruth TruthFromLabels(std::span<const Detection> detections,
                            std::span<const std::pair<std::int64_t, ObjectClass>> labels,
                            std::span<const LabelledObject> areas) {
  const std::map<std::int64_t, ObjectClass> label_of(labels.begin(), labels.end());
  std::set<std::int64_t> replaced;
  FlightTruth truth;
  for (const LabelledObject& a : areas) {
    if (a.cells.empty()) continue;
    for (std::int64_t id : DetectionsReplacedBy(detections, a)) replaced.insert(id);
    truth.objects.push_back(a);
  }
  for (const auto& d : detections) {
    if (replaced.count(d.id)) continue;
    auto it = label_of.find(d.id);
    truth.objects.push_back(
        {it == label_of.end() ? d.object_class : it->second, d.footprint.cells});
  }
  return truth;
}

absl::Status SiteClassifierParams::Validate() const {
  DIGMAP_RETURN_IF_ERROR(perception.Validate());
  DIGMAP_RETURN_IF_ERROR(train.Validate());
  if (max_folds < 1) return absl::InvalidArgumentError("SiteClassifierParams.max_folds must be >= 1");
  if (min_class_labels < 0) {
    return absl::InvalidArgumentError("SiteClassifierParams.min_class_labels must be >= 0");
  }
  return absl::OkStatus();
}

absl::StatusOr<SiteClassifierTraining> TrainSiteClassifier(
    const SiteGrid& grid, std::span<const LayeredRaster* const> dems,
    std::span<const FlightTruth> truths, const SiteClassifierParams& params,
    const CancelToken& cancel, std::span<const OtherSiteFlights> others) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (dems.size() != truths.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat(dems.size(), " flights but ", truths.size(), " truths"));
  }
  if (dems.size() < 2) {
    return absl::FailedPreconditionError(
        absl::StrCat("training needs at least 2 labelled flights; got ", dems.size()));
  }
  DIGMAP_ASSIGN_OR_RETURN(auto labelled, SegmentLabelledDays(dems, truths, params.perception,
                                                             {}, cancel));
  std::vector<LabelledFlight> borrowed;  // other sites' flights, each site's days in order
  for (const OtherSiteFlights& o : others) {
    DIGMAP_ASSIGN_OR_RETURN(auto site, SegmentLabelledDays(o.dems, o.truths, params.perception,
                                                           {}, cancel));
    borrowed.insert(borrowed.end(), std::make_move_iterator(site.begin()),
                    std::make_move_iterator(site.end()));
  }
  // The flight `test` scored by model `m`: its detections against the operator's labels.
  ConfusionMatrix confusion{};
  auto evaluate = [&](const PerceptionModel& m, std::size_t test) {
    const SegmentedFlight& seg = labelled[test].segmented;
    const auto predictions = PredictNodes(seg, m.forest);
    const auto selected = SelectNodes(seg, predictions, params.perception.selection, m.weights);
    const auto detections =
        MakeDetections(*dems[test], seg, predictions, selected, params.perception);
    const FlightMetrics metrics = EvaluateDetections(grid, detections, truths[test]);
    for (int t = 0; t <= kNumObjectClasses; ++t) {
      for (int p = 0; p <= kNumObjectClasses; ++p) confusion[t][p] += metrics.confusion[t][p];
    }
    return metrics.objects;
  };
  const std::size_t n = labelled.size();
  std::vector<const LabelledFlight*> train, validation;
  for (std::size_t i = 0; i + 1 < n; ++i) train.push_back(&labelled[i]);
  for (const LabelledFlight& b : borrowed) train.push_back(&b);
  validation.push_back(&labelled.back());
  DIGMAP_ASSIGN_OR_RETURN(PerceptionModel model,
                          TrainModel(train, validation, params.train, cancel));
  ClassCounts counts;
  int folds = 0;
  std::string scored;
  if (n >= 3) {
    const std::size_t num_folds = std::min(static_cast<std::size_t>(params.max_folds), n);
    for (std::size_t t = n - num_folds; t < n; ++t) {
      const std::size_t v = t > 0 ? t - 1 : t + 1;
      std::vector<const LabelledFlight*> fold_train, fold_weights = {&labelled[v]};
      for (std::size_t i = 0; i < n; ++i) {
        if (i != t && i != v) fold_train.push_back(&labelled[i]);
      }
      for (const LabelledFlight& b : borrowed) fold_train.push_back(&b);
      DIGMAP_ASSIGN_OR_RETURN(auto fold_model,
                              TrainModel(fold_train, fold_weights, params.train, cancel));
      counts.Add(evaluate(fold_model, t));
    }
    folds = static_cast<int>(num_folds);
    scored = absl::StrCat("cross-validated over ", num_folds, " held-out flights");
  } else {
    counts = evaluate(model, n - 1);
    scored = "scored on the newest flight, which also fitted the class weights";
  }
  const std::size_t own = n - 1;
  std::string description = absl::StrCat(
      "trained on ", own, " labelled flights",
      borrowed.empty() ? std::string()
                       : absl::StrCat(" and ", borrowed.size(), " of ", others.size(),
                                      " other site(s)"),
      ", class weights on the newest; ", scored, ": mean IoU ",
      std::round(counts.MeanIou() * 1000) / 1000);
  SiteClassifierTraining out{std::move(model), static_cast<int>(own),
                             static_cast<int>(borrowed.size()), counts, folds,
                             std::move(description), {}, {}, {}};
  out.confusion = confusion;
  for (const LabelledFlight* f : train) {  // the labelled objects the model learnt from
    for (const LabelledObject& o : f->truth.objects) ++out.labels[ToIndex(o.object_class)];
  }
  for (const LabelledObject& o : labelled.back().truth.objects) {
    ++out.labels[ToIndex(o.object_class)];
  }
  for (ObjectClass c : kAllObjectClasses) {
    const std::int64_t n = out.labels[ToIndex(c)];
    if (n < params.min_class_labels) {
      out.warnings.push_back(absl::StrCat(std::string(ObjectClassName(c)), ": ", n, " labelled objects (fewer than ",
                                          params.min_class_labels, "): its score is not reliable"));
    }
  }
  return out;
}

std::array<double, kNumObjectClasses> ClassAccuracy(const ConfusionMatrix& confusion) {
  std::array<double, kNumObjectClasses> out;
  for (int c = 0; c < kNumObjectClasses; ++c) {
    std::int64_t row = 0;
    for (int p = 0; p <= kNumObjectClasses; ++p) row += confusion[c][p];
    out[c] = row > 0 ? static_cast<double>(confusion[c][c]) / static_cast<double>(row)
                     : std::nan("");
  }
  return out;
}

absl::StatusOr<LabelledSurface> MakeLabelledSurface(int rows, int cols,
                                                    std::vector<std::uint8_t> rgb,
                                                    std::span<const std::uint8_t> covered,
                                                    Layer height, const Layer& labels) {
  const auto n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  if (rgb.size() != 3 * n || covered.size() != n || height.rows() != rows ||
      height.cols() != cols || labels.rows() != rows || labels.cols() != cols) {
    return absl::InvalidArgumentError("orthophoto, heights and labels differ in size");
  }
  LabelledSurface out;
  out.rows = rows;
  out.cols = cols;
  out.rgb = std::move(rgb);
  out.height = std::move(height);
  out.labels.assign(n, surface::kUndefined);
  for (std::size_t i = 0; i < n; ++i) {
    const float v = labels.data()[i];
    if (std::isfinite(v) && covered[i]) out.labels[i] = static_cast<std::uint8_t>(v);
  }
  return out;
}

namespace {

absl::StatusOr<surface::ColourDepthClassifier> TrainOn(
    const std::vector<const LabelledSurface*>& flights) {
  DIGMAP_ASSIGN_OR_RETURN(auto model, surface::ColourDepthClassifier::Create(
                                          surface::ColourDepthParams{}, SurfaceClassNames()));
  for (const LabelledSurface* f : flights) DIGMAP_RETURN_IF_ERROR(model.Train(f->Image(), f->labels));
  return model;
}

}  // namespace

absl::StatusOr<SiteSurfaceTraining> TrainSiteSurfaceModel(std::span<const LabelledSurface> flights,
                                                          const CancelToken& cancel) {
  if (flights.size() < 2) {
    return absl::FailedPreconditionError(absl::StrCat(
        "training needs surface labels on at least 2 flights; got ", flights.size()));
  }
  surface::SurfaceConfusion held_out(kNumSurfaceClasses);
  for (std::size_t test = 0; test < flights.size(); ++test) {
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    std::vector<const LabelledSurface*> train;
    for (std::size_t k = 0; k < flights.size(); ++k) {
      if (k != test) train.push_back(&flights[k]);
    }
    DIGMAP_ASSIGN_OR_RETURN(auto fold, TrainOn(train));
    DIGMAP_ASSIGN_OR_RETURN(auto predicted, fold.Classify(flights[test].Image()));
    DIGMAP_RETURN_IF_ERROR(held_out.Add(predicted, flights[test].labels));
  }
  std::vector<const LabelledSurface*> all;
  for (const auto& f : flights) all.push_back(&f);
  DIGMAP_ASSIGN_OR_RETURN(auto model, TrainOn(all));
  std::string description =
      absl::StrCat("site: ", model.trained_cells(), " labelled cells of ", flights.size(),
                   " flights; held out one flight at a time: accuracy ",
                   absl::StrFormat("%.3f", held_out.accuracy()), ", mean IoU ",
                   absl::StrFormat("%.3f", held_out.mean_iou()));
  return SiteSurfaceTraining{std::move(model), std::move(held_out),
                             static_cast<int>(flights.size()), std::move(description)};
}

}  // namespace digmap::pipeline
