// The per-flight perception chain and the model envelope.
#include "core/pipeline/perception.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/strip.h"
#include "absl/strings/str_split.h"
#include "core/common/status_macros.h"
#include "core/ground/dem_layers.h"

namespace digmap::pipeline {
namespace {

constexpr char kModelMagic[] = "DIGMAP-MODEL 2";
constexpr char kModelMagicV1[] = "DIGMAP-MODEL 1";

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

absl::Status PerceptionParams::Validate() const {
  DIGMAP_RETURN_IF_ERROR(ground.Validate());
  DIGMAP_RETURN_IF_ERROR(clusters.Validate());
  DIGMAP_RETURN_IF_ERROR(subclusters.Validate());
  DIGMAP_RETURN_IF_ERROR(features.Validate());
  DIGMAP_RETURN_IF_ERROR(groups.Validate());
  if (min_detection_cells < 1) {
    return absl::InvalidArgumentError("PerceptionParams.min_detection_cells must be >= 1");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> PerceptionModel::ToBytes() const {
  DIGMAP_ASSIGN_OR_RETURN(std::string forest_bytes, forest.ToBytes());
  std::string out = absl::StrCat(kModelMagic, "\nweights:");
  for (double w : weights) absl::StrAppend(&out, " ", absl::StrFormat("%.17g", w));
  absl::StrAppend(&out, "\ncalibration: ", calibration.ToString(), "\n");
  out += forest_bytes;
  return out;
}

absl::StatusOr<PerceptionModel> PerceptionModel::FromBytes(const std::string& bytes) {
  const std::size_t l1 = bytes.find('\n');
  const bool v2 = l1 != std::string::npos && bytes.compare(0, l1, kModelMagic) == 0;
  if (l1 == std::string::npos || (!v2 && bytes.compare(0, l1, kModelMagicV1) != 0)) {
    return absl::DataLossError("not a digmap perception model (bad magic)");
  }
  std::size_t l2 = bytes.find('\n', l1 + 1);
  if (l2 == std::string::npos) return absl::DataLossError("perception model truncated");
  absl::string_view line(bytes.data() + l1 + 1, l2 - l1 - 1);
  if (!absl::ConsumePrefix(&line, "weights:")) {
    return absl::DataLossError("perception model lacks its weights line");
  }
  std::vector<absl::string_view> parts = absl::StrSplit(line, ' ', absl::SkipEmpty());
  if (parts.size() != static_cast<std::size_t>(kNumObjectClasses)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "perception model has ", parts.size(), " class weights, this build has ",
        kNumObjectClasses, " classes"));
  }
  classify::ClassWeights w;
  for (int k = 0; k < kNumObjectClasses; ++k) {
    if (!absl::SimpleAtod(parts[k], &w[k]) || !(w[k] > 0) || !std::isfinite(w[k])) {
      return absl::DataLossError(absl::StrCat("bad class weight '", parts[k], "'"));
    }
  }
  classify::Calibration calibration;
  if (v2) {
    const std::size_t l3 = bytes.find('\n', l2 + 1);
    if (l3 == std::string::npos) return absl::DataLossError("perception model truncated");
    absl::string_view cal(bytes.data() + l2 + 1, l3 - l2 - 1);
    if (!absl::ConsumePrefix(&cal, "calibration:")) {
      return absl::DataLossError("perception model lacks its calibration line");
    }
    absl::StatusOr<classify::Calibration> parsed = classify::Calibration::Parse(std::string(cal));
    if (!parsed.ok()) return absl::DataLossError(parsed.status().message());
    calibration = *std::move(parsed);
    l2 = l3;
  }
  DIGMAP_ASSIGN_OR_RETURN(classify::ForestClassifier forest,
                          classify::ForestClassifier::FromBytes(bytes.substr(l2 + 1)));
  return PerceptionModel{std::move(forest), w, std::move(calibration)};
}

absl::Status PerceptionModel::SaveFile(const std::string& path) const {
  DIGMAP_ASSIGN_OR_RETURN(std::string bytes, ToBytes());
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return absl::InternalError(absl::StrCat("cannot open '", path, "' for writing"));
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) return absl::InternalError(absl::StrCat("writing '", path, "' failed"));
  return absl::OkStatus();
}

absl::StatusOr<PerceptionModel> PerceptionModel::LoadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return absl::NotFoundError(absl::StrCat("cannot open model file '", path, "'"));
  std::stringstream ss;
  ss << f.rdbuf();
  absl::StatusOr<PerceptionModel> m = FromBytes(ss.str());
  if (!m.ok()) {
    return absl::Status(m.status().code(), absl::StrCat("'", path, "': ", m.status().message()));
  }
  return m;
}

namespace {

// SegmentFlight after its ground step (out.ground and out.height_above_ground set):
// clusters, subcluster trees and the features of every tree node.
absl::Status SegmentObjects(const LayeredRaster& dem, const ground::DemLayers& layers,
                            const PerceptionParams& params, const SegmentOptions& options,
                            PerceptionWorkspace& ws, SegmentedFlight& out,
                            const CancelToken& cancel) {
  const SiteGrid& grid = dem.grid();
  out.grid = grid;
  out.clusters.clear();
  out.trees.clear();
  out.node_features.clear();
  out.node_points.clear();
  out.seconds_trees = out.seconds_features = 0.0;
  auto t0 = std::chrono::steady_clock::now();
  DIGMAP_ASSIGN_OR_RETURN(out.clusters,
                          segment::ExtractClusters(layers, out.height_above_ground,
                                                   params.clusters, ws.clusters, cancel));
  out.seconds_clusters = Seconds(t0);
  DIGMAP_ASSIGN_OR_RETURN(classify::DemView view, classify::DemView::Create(dem, out.ground));
  segment::SubclusterWorkspace& sws = ws.subclusters;
  out.trees.reserve(out.clusters.size());
  t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < out.clusters.size(); ++i) {
    if (i % 256 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    out.trees.push_back(segment::BuildSubclusterTree(out.clusters[i], params.subclusters, sws));
  }
  DIGMAP_RETURN_IF_ERROR(segment::GroupClusters(grid.rows, grid.cols, grid.cell_size,
                                                params.groups, out.clusters, out.trees));
  out.seconds_trees += Seconds(t0);
  out.node_features.reserve(out.trees.size());
  t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < out.trees.size(); ++i) {
    if (i % 256 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    const segment::SubclusterTree& tree = out.trees[i];
    std::vector<classify::FeatureVector> feats(tree.nodes.size());
    std::vector<classify::ObjectPoints> pts;
    for (std::size_t n = 0; n < tree.nodes.size(); ++n) {
      DIGMAP_ASSIGN_OR_RETURN(classify::ObjectPoints p,
                              classify::CollectObjectPoints(view, tree.nodes[n].cells,
                                                            params.features));
      feats[n] = classify::ComputeFeatures(p);
      if (options.keep_node_points) pts.push_back(std::move(p));
    }
    out.node_features.push_back(std::move(feats));
    if (options.keep_node_points) out.node_points.push_back(std::move(pts));
  }
  out.seconds_features += Seconds(t0);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<SegmentedFlight> SegmentFlight(const LayeredRaster& dem,
                                              const ground::EarlierGrounds& previous,
                                              const PerceptionParams& params,
                                              const SegmentOptions& options,
                                              const CancelToken& cancel) {
  PerceptionWorkspace ws;
  SegmentedFlight out;
  DIGMAP_RETURN_IF_ERROR(SegmentFlight(dem, previous, params, options, ws, out, cancel));
  return out;
}

absl::Status SegmentFlight(const LayeredRaster& dem, const ground::EarlierGrounds& previous,
                           const PerceptionParams& params, const SegmentOptions& options,
                           PerceptionWorkspace& ws, SegmentedFlight& out,
                           const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  DIGMAP_ASSIGN_OR_RETURN(ground::DemLayers layers, ground::ResolveDemLayers(dem));
  const SiteGrid& grid = dem.grid();
  for (const Layer* p : previous.days) {
    if (p == nullptr || p->rows() != grid.rows || p->cols() != grid.cols) {
      return absl::InvalidArgumentError("a previous day's ground is missing or of another size");
    }
  }
  auto t0 = std::chrono::steady_clock::now();
  ground::FlightGround& fg = ws.flight_ground;
  // The outputs move into `out` and back into the workspace next time (buffers reused).
  std::swap(fg.day_ground, out.day_ground);
  std::swap(fg.ground, out.ground);
  std::swap(fg.height_above_ground, out.height_above_ground);
  std::swap(fg.source, out.ground_source);
  DIGMAP_RETURN_IF_ERROR(ground::EstimateFlightGround(*layers.lowest, *layers.top, previous,
                                                      grid.cell_size, params.ground, ws.ground,
                                                      fg, cancel));
  std::swap(fg.day_ground, out.day_ground);
  std::swap(fg.ground, out.ground);
  std::swap(fg.height_above_ground, out.height_above_ground);
  std::swap(fg.source, out.ground_source);
  out.ground_bump_cells = fg.bump_cells;
  out.ground_history = fg.history;
  out.seconds_ground = Seconds(t0);
  return SegmentObjects(dem, layers, params, options, ws, out, cancel);
}

absl::Status SegmentOnGround(const LayeredRaster& dem, const Layer& ground,
                             const PerceptionParams& params, const SegmentOptions& options,
                             PerceptionWorkspace& ws, SegmentedFlight& out,
                             const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  DIGMAP_ASSIGN_OR_RETURN(ground::DemLayers layers, ground::ResolveDemLayers(dem));
  const SiteGrid& grid = dem.grid();
  if (ground.rows() != grid.rows || ground.cols() != grid.cols) {
    return absl::InvalidArgumentError("the flight's ground is of another size than its DEM");
  }
  const auto t0 = std::chrono::steady_clock::now();
  out.day_ground = Layer();
  out.ground_source.clear();
  out.ground_bump_cells = 0;
  out.ground_history = {};
  out.ground = ground;
  // As EstimateFlightGround computes it from the ground it settled on.
  DIGMAP_RETURN_IF_ERROR(ground::ComputeHeightAboveGround(*layers.top, out.ground, out.ground,
                                                          out.height_above_ground));
  out.seconds_ground = Seconds(t0);
  return SegmentObjects(dem, layers, params, options, ws, out, cancel);
}

absl::StatusOr<std::vector<Detection>> RedetectFlight(const LayeredRaster& dem,
                                                      const Layer& ground,
                                                      const PerceptionModel& model,
                                                      const PerceptionParams& params,
                                                      PerceptionWorkspace& ws,
                                                      SegmentedFlight& segmented,
                                                      const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(SegmentOnGround(dem, ground, params, {}, ws, segmented, cancel));
  DIGMAP_RETURN_IF_ERROR(cancel.Check());
  return DetectObjects(dem, segmented, model, params);
}

NodePredictions PredictNodes(const SegmentedFlight& flight,
                             const classify::ForestClassifier& forest) {
  std::vector<classify::FeatureVector> all;
  for (const auto& t : flight.node_features) all.insert(all.end(), t.begin(), t.end());
  const std::vector<classify::Prediction> pred = forest.PredictBatch(all);
  NodePredictions out(flight.node_features.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i].assign(pred.begin() + static_cast<std::ptrdiff_t>(k),
                  pred.begin() + static_cast<std::ptrdiff_t>(k + flight.node_features[i].size()));
    k += flight.node_features[i].size();
  }
  return out;
}

classify::ScoredTree ToScoredTree(const segment::SubclusterTree& tree,
                                  std::span<const classify::Prediction> predictions) {
  classify::ScoredTree t;
  t.children.reserve(tree.nodes.size());
  for (std::size_t n = 0; n < tree.nodes.size(); ++n) {
    t.children.push_back(tree.nodes[n].children);
    t.object_class.push_back(n < predictions.size() ? predictions[n].object_class
                                                    : ObjectClass::kNoise);
    t.confidence.push_back(n < predictions.size() ? predictions[n].confidence : 0.0f);
  }
  if (t.children.empty()) {
    t.children.emplace_back();
    t.object_class.push_back(ObjectClass::kNoise);
    t.confidence.push_back(0.0f);
  }
  return t;
}

std::vector<std::vector<int>> SelectNodes(const SegmentedFlight& flight,
                                          const NodePredictions& predictions, SelectionMode mode,
                                          const classify::ClassWeights& weights,
                                          bool collapse_noise) {
  std::vector<std::vector<int>> out(flight.trees.size());
  for (std::size_t i = 0; i < flight.trees.size(); ++i) {
    const segment::SubclusterTree& tree = flight.trees[i];
    if (tree.nodes.empty()) continue;
    switch (mode) {
      case SelectionMode::kNoSubclusters:
        out[i] = {0};
        break;
      case SelectionMode::kMaxSubclusters:
        for (std::size_t n = 0; n < tree.nodes.size(); ++n) {
          if (tree.nodes[n].children.empty()) out[i].push_back(static_cast<int>(n));
        }
        break;
      case SelectionMode::kWeighted:
      case SelectionMode::kUnweighted:
        out[i] = classify::SelectCut(ToScoredTree(tree, predictions[i]),
                                     mode == SelectionMode::kWeighted
                                         ? weights
                                         : classify::UnitClassWeights(),
                                     collapse_noise);
        break;
    }
  }
  return out;
}

namespace {

// A detection's class, confidence and class distribution from the forest's prediction (the
// "part" share, the votes that this is not one whole object, lowers the confidence but is
// no class).
void SetClass(const classify::Prediction& p, Detection& d) {
  d.object_class = p.object_class;
  d.confidence = p.confidence;
  const float whole = 1.0f - p.part;
  for (int k = 0; k < kNumObjectClasses; ++k) {
    d.probabilities[k] = whole > 0.0f ? p.probabilities[k] / whole : 0.0f;
  }
  if (!(whole > 0.0f)) d.probabilities[ToIndex(ObjectClass::kNoise)] = 1.0f;
}

}  // namespace

std::vector<Detection> MakeDetections(const LayeredRaster& dem, const SegmentedFlight& flight,
                                      const NodePredictions& predictions,
                                      const std::vector<std::vector<int>>& selected,
                                      const PerceptionParams& params) {
  std::vector<Detection> out;
  absl::StatusOr<classify::DemView> view = classify::DemView::Create(dem, flight.ground);
  if (!view.ok()) return out;
  const SiteGrid& grid = flight.grid;
  const double cs = grid.cell_size;
  for (std::size_t i = 0; i < selected.size(); ++i) {
    for (int n : selected[i]) {
      const segment::SubclusterNode& node = flight.trees[i].nodes[n];
      if (static_cast<int>(node.cells.size()) < params.min_detection_cells) continue;
      Detection d;
      d.id = static_cast<std::int64_t>(out.size()) + 1;
      SetClass(predictions[i][n], d);
      d.footprint.cells = node.cells;
      absl::StatusOr<classify::ObjectPoints> pts =
          classify::CollectObjectPoints(*view, node.cells, params.features);
      const double yaw = pts.ok() ? pts->axis_yaw : 0.0;
      const double ux = std::cos(yaw), uy = std::sin(yaw);
      const WorldPoint ref = grid.CellCenter(node.cells[0]);
      double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
      float hmax = 0.0f;
      for (CellIndex c : node.cells) {
        const WorldPoint w = grid.CellCenter(c);
        const double dx = w.x - ref.x, dy = w.y - ref.y;
        const double u = dx * ux + dy * uy, v = -dx * uy + dy * ux;
        umin = std::min(umin, u);
        umax = std::max(umax, u);
        vmin = std::min(vmin, v);
        vmax = std::max(vmax, v);
        const float h = flight.height_above_ground.at(c);
        if (!IsMissing(h)) hmax = std::max(hmax, h);
      }
      const double uc = 0.5 * (umin + umax), vc = 0.5 * (vmin + vmax);
      d.box.center = {ref.x + uc * ux - vc * uy, ref.y + uc * uy + vc * ux};
      d.box.length = umax - umin + cs;
      d.box.width = vmax - vmin + cs;
      d.box.yaw = yaw;
      if (d.box.width > d.box.length) {  // the points' main axis may differ from the cells'
        std::swap(d.box.length, d.box.width);
        d.box.yaw = yaw + 0.5 * std::numbers::pi;
      }
      d.box.yaw = std::remainder(d.box.yaw, 2.0 * std::numbers::pi);
      d.max_height = hmax;
      out.push_back(std::move(d));
    }
  }
  return out;
}

absl::StatusOr<FlightPerception> PerceiveFlight(const LayeredRaster& dem,
                                                const ground::EarlierGrounds& previous,
                                                const PerceptionModel& model,
                                                const PerceptionParams& params,
                                                const CancelToken& cancel) {
  PerceptionWorkspace ws;
  FlightPerception out;
  DIGMAP_RETURN_IF_ERROR(PerceiveFlight(dem, previous, model, params, ws, out, cancel));
  return out;
}

absl::Status PerceiveFlight(const LayeredRaster& dem, const ground::EarlierGrounds& previous,
                            const PerceptionModel& model, const PerceptionParams& params,
                            PerceptionWorkspace& ws, FlightPerception& out,
                            const CancelToken& cancel) {
  auto t0 = std::chrono::steady_clock::now();
  DIGMAP_RETURN_IF_ERROR(SegmentFlight(dem, previous, params, {}, ws, out.segmented, cancel));
  out.seconds_segment = Seconds(t0);
  t0 = std::chrono::steady_clock::now();
  DIGMAP_RETURN_IF_ERROR(cancel.Check());
  out.detections = DetectObjects(dem, out.segmented, model, params);
  out.seconds_classify = Seconds(t0);
  return absl::OkStatus();
}

std::vector<Detection> DetectObjects(const LayeredRaster& dem, const SegmentedFlight& flight,
                                     const PerceptionModel& model,
                                     const PerceptionParams& params) {
  const NodePredictions pred = PredictNodes(flight, model.forest);
  const auto selected = SelectNodes(flight, pred, params.selection, model.weights,
                                    params.collapse_noise_splits);
  std::vector<Detection> out = MakeDetections(dem, flight, pred, selected, params);
  for (Detection& d : out) d.confidence = model.calibration.Apply(d.confidence);
  return out;
}

absl::Status ReclassifyDetections(const LayeredRaster& dem, const Layer& ground,
                                  const PerceptionModel& model, const PerceptionParams& params,
                                  std::span<Detection> detections, const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(const classify::DemView view, classify::DemView::Create(dem, ground));
  std::vector<classify::FeatureVector> features(detections.size());
  for (std::size_t i = 0; i < detections.size(); ++i) {
    if (i % 256 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    DIGMAP_ASSIGN_OR_RETURN(features[i],
                            classify::ComputeObjectFeatures(view, detections[i].footprint.cells,
                                                            params.features));
  }
  DIGMAP_RETURN_IF_ERROR(cancel.Check());
  const std::vector<classify::Prediction> predicted = model.forest.PredictBatch(features);
  for (std::size_t i = 0; i < detections.size(); ++i) {
    SetClass(predicted[i], detections[i]);
    detections[i].confidence = model.calibration.Apply(detections[i].confidence);
  }
  return absl::OkStatus();
}

segment::ClusterScorer MakeClusterScorer(const classify::DemView& view,
                                         const classify::ForestClassifier& forest,
                                         const classify::FeatureParams& params) {
  return [&view, &forest, params](std::span<const CellIndex> cells) {
    segment::ClusterScore score;
    absl::StatusOr<classify::FeatureVector> f =
        classify::ComputeObjectFeatures(view, cells, params);
    if (!f.ok()) return score;
    const classify::Prediction p = forest.Predict(*f);
    score.object_class = p.object_class;
    score.confidence = p.confidence;
    return score;
  };
}

}  // namespace digmap::pipeline
