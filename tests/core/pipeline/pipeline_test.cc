// The per-flight perception chain on a simulated site: accuracy thresholds, detections,
// the scorer adapter and the model envelope.
#include <cmath>
#include <numbers>
#include <set>

#include "absl/strings/str_replace.h"
#include "clients/simdata/default_models.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/labelling.h"
#include "core/pipeline/perception.h"
#include "core/pipeline/site_training.h"
#include "core/pipeline/training.h"
#include "core/sim/site_simulator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace digmap::pipeline {
namespace {

using simdata::TrainOnSimulatedSite;
using simdata::TruthFromSim;

// Six simulated days of the default site (layout 0) and one hold-out day (layout 1),
// segmented once for all tests.
struct Fixture {
  std::vector<LayeredRaster> dems;
  std::vector<LabelledFlight> flights;
  LayeredRaster holdout_dem;
  std::vector<LabelledFlight> holdout;
  PerceptionParams params;
};

const Fixture& GetFixture() {
  static const Fixture* f = [] {
    auto* fx = new Fixture;
    auto make = [&](const sim::SimConfig& config, std::vector<LayeredRaster>& dems,
                    std::vector<LabelledFlight>& flights) {
      absl::StatusOr<sim::SiteSimulator> s = sim::SiteSimulator::Create(config);
      EXPECT_TRUE(s.ok()) << s.status();
      std::vector<FlightTruth> truths;
      for (int d = 0; d < config.num_days; ++d) {
        absl::StatusOr<sim::DayFlight> day = s->Day(d);
        EXPECT_TRUE(day.ok()) << day.status();
        truths.push_back(TruthFromSim(*day));
        dems.push_back(std::move(day->dem));
      }
      std::vector<const LayeredRaster*> ptrs;
      for (const auto& d : dems) ptrs.push_back(&d);
      absl::StatusOr<std::vector<LabelledFlight>> lf =
          SegmentLabelledDays(ptrs, truths, fx->params);
      EXPECT_TRUE(lf.ok()) << lf.status();
      flights = *std::move(lf);
    };
    make(sim::SimConfig::Default(), fx->dems, fx->flights);
    sim::SimConfig hold = sim::SimConfig::Default();
    hold.layout = 1;
    hold.seed = 1001;
    hold.num_days = 1;
    std::vector<LayeredRaster> hd;
    make(hold, hd, fx->holdout);
    fx->holdout_dem = std::move(hd[0]);
    return fx;
  }();
  return *f;
}

TrainParams FastTraining() {
  TrainParams p;
  p.forest.num_trees = 30;
  return p;
}

// Model of the paper's fold for test day 6: train on days 1-4, validate on day 5.
const PerceptionModel& FoldModel() {
  static const PerceptionModel* m = [] {
    const Fixture& fx = GetFixture();
    std::vector<const LabelledFlight*> tr = {&fx.flights[0], &fx.flights[1], &fx.flights[2],
                                             &fx.flights[3]};
    std::vector<const LabelledFlight*> va = {&fx.flights[4]};
    absl::StatusOr<PerceptionModel> model = TrainModel(tr, va, FastTraining());
    EXPECT_TRUE(model.ok()) << model.status();
    return new PerceptionModel(*std::move(model));
  }();
  return *m;
}

double SelectionAccuracyOf(const LabelledFlight& f, const NodePredictions& pred,
                           SelectionMode mode, const classify::ClassWeights& w, bool collapse) {
  const auto sel = SelectNodes(f.segmented, pred, mode, w, collapse);
  int n = 0, ok = 0;
  for (std::size_t i = 0; i < sel.size(); ++i) {
    if (f.segmented.trees[i].nodes[0].children.empty()) continue;
    auto a = sel[i];
    auto b = OracleCut(f.segmented.trees[i], f.matches[i]);
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    ++n;
    ok += a == b;
  }
  return n == 0 ? 1.0 : static_cast<double>(ok) / n;
}

TEST(PipelineTest, SegmentationFindsMostObjects) {
  const Fixture& fx = GetFixture();
  ASSERT_EQ(fx.flights.size(), 6u);
  int objects = 0, reachable = 0;
  for (const LabelledFlight& f : fx.flights) {
    EXPECT_EQ(f.segmented.trees.size(), f.segmented.clusters.size());
    std::vector<char> hit(f.truth.objects.size(), 0);
    for (const auto& tm : f.matches) {
      for (const NodeMatch& m : tm) {
        if (m.object >= 0) hit[m.object] = 1;
      }
    }
    objects += static_cast<int>(hit.size());
    for (char h : hit) reachable += h;
  }
  // Some tree node matches (IoU >= 0.5) at least 85% of the visible true objects.
  EXPECT_GT(objects, 100);
  EXPECT_GE(reachable, 0.85 * objects) << reachable << " / " << objects;
}

TEST(PipelineTest, AccuracyOnTheSimulatedSite) {
  const Fixture& fx = GetFixture();
  const PerceptionModel& model = FoldModel();
  const LabelledFlight& test = fx.flights[5];
  const NodePredictions pred = PredictNodes(test.segmented, model.forest);
  const auto sel = SelectNodes(test.segmented, pred, SelectionMode::kWeighted, model.weights,
                               fx.params.collapse_noise_splits);
  const std::vector<Detection> det = MakeDetections(fx.dems[5], test.segmented, pred, sel,
                                                    fx.params);
  const FlightMetrics m = EvaluateDetections(test.segmented.grid, det, test.truth);
  EXPECT_GE(m.objects.MeanIou(), 0.72);
  EXPECT_GE(m.cells.MeanIou(), 0.65);
  const auto iou = m.objects.Iou();
  // One day holds 5-8 objects of a class: one miss moves a class's IoU by 0.1-0.2.
  EXPECT_GE(iou[ToIndex(ObjectClass::kDumpTruck)], 0.7);
  EXPECT_GE(iou[ToIndex(ObjectClass::kBackhoe)], 0.7);
  EXPECT_GE(iou[ToIndex(ObjectClass::kPersonalVehicle)], 0.7);

  // Hold-out layout, never trained on.
  const LabelledFlight& hold = fx.holdout[0];
  const NodePredictions hp = PredictNodes(hold.segmented, model.forest);
  const auto hs = SelectNodes(hold.segmented, hp, SelectionMode::kWeighted, model.weights,
                              fx.params.collapse_noise_splits);
  const FlightMetrics hm = EvaluateDetections(
      hold.segmented.grid, MakeDetections(fx.holdout_dem, hold.segmented, hp, hs, fx.params),
      hold.truth);
  EXPECT_GE(hm.objects.MeanIou(), 0.65);

  // Subcluster selection: weighted + noise collapse beats Max-SC clearly and is within
  // reach of No-SC on one day (digmap-eval reports the averages).
  const double weighted =
      SelectionAccuracyOf(test, pred, SelectionMode::kWeighted, model.weights, true);
  const double no_sc =
      SelectionAccuracyOf(test, pred, SelectionMode::kNoSubclusters, model.weights, false);
  const double max_sc =
      SelectionAccuracyOf(test, pred, SelectionMode::kMaxSubclusters, model.weights, false);
  const double unit =
      SelectionAccuracyOf(test, pred, SelectionMode::kUnweighted, model.weights, false);
  EXPECT_GT(weighted, max_sc + 0.5);
  EXPECT_GE(weighted, no_sc - 0.05);
  // The weights are kept only when they beat unit weights on the validation day; on one
  // test day (about 45 split trees, 0.023 a tree) they may lose a tree or two.
  EXPECT_GE(weighted, unit - 0.05);
}

TEST(PipelineTest, DetectionsAreWellFormed) {
  const Fixture& fx = GetFixture();
  absl::StatusOr<FlightPerception> p = PerceiveFlight(fx.dems[1], {}, FoldModel(), fx.params);
  ASSERT_TRUE(p.ok()) << p.status();
  ASSERT_GT(p->detections.size(), 20u);
  std::set<std::int64_t> ids;
  std::set<std::pair<int, int>> cells;
  const SiteGrid& grid = fx.dems[1].grid();
  for (const Detection& d : p->detections) {
    ids.insert(d.id);
    EXPECT_GT(d.max_height, 0.5f);
    float sum = 0;
    for (float v : d.probabilities) sum += v;
    EXPECT_NEAR(sum, 1.0f, 1e-4);
    // The class is the most probable; the confidence is the calibrated chance that the
    // detection is right (docs/evaluation.md), a probability.
    for (float v : d.probabilities) EXPECT_LE(v, d.probabilities[ToIndex(d.object_class)]);
    EXPECT_GE(d.confidence, 0.0f);
    EXPECT_LE(d.confidence, 1.0f);
    ASSERT_FALSE(d.footprint.empty());
    // The box holds every footprint cell centre and is not much larger than the footprint.
    OrientedBox grown = d.box;
    grown.length += 1e-6;
    grown.width += 1e-6;
    for (CellIndex c : d.footprint.cells) {
      EXPECT_TRUE(grown.Contains(grid.CellCenter(c)));
      EXPECT_TRUE(cells.insert({c.row, c.col}).second) << "cell in two detections";
    }
    EXPECT_GE(d.box.length * d.box.width + 1e-9, d.footprint.AreaM2(grid) * 0.999);
    EXPECT_GE(d.box.length + 1e-9, d.box.width);
  }
  EXPECT_EQ(ids.size(), p->detections.size());
  EXPECT_EQ(*ids.begin(), 1);
}

TEST(PipelineTest, ScorerAdapterAgreesWithSelectNodes) {
  const Fixture& fx = GetFixture();
  const LabelledFlight& f = fx.flights[2];
  const PerceptionModel& model = FoldModel();
  absl::StatusOr<classify::DemView> view = classify::DemView::Create(fx.dems[2], f.segmented.ground);
  ASSERT_TRUE(view.ok());
  const segment::ClusterScorer scorer = MakeClusterScorer(*view, model.forest);
  const NodePredictions pred = PredictNodes(f.segmented, model.forest);
  const auto mine = SelectNodes(f.segmented, pred, SelectionMode::kWeighted, model.weights);
  int compared = 0;
  for (std::size_t i = 0; i < f.segmented.trees.size(); ++i) {
    if (f.segmented.trees[i].nodes[0].children.empty()) continue;
    const segment::Selection s = segment::SelectSubclusters(f.segmented.trees[i], scorer,
                                                            model.weights);
    EXPECT_EQ(s.nodes, mine[i]) << "tree " << i;
    for (std::size_t k = 0; k < s.nodes.size(); ++k) {
      EXPECT_EQ(s.scores[k].object_class, pred[i][s.nodes[k]].object_class);
      EXPECT_FLOAT_EQ(s.scores[k].confidence, pred[i][s.nodes[k]].confidence);
    }
    ++compared;
  }
  EXPECT_GT(compared, 5);
}

TEST(PipelineTest, ModelBytesRoundTripAndRefusal) {
  const Fixture& fx = GetFixture();
  const PerceptionModel& model = FoldModel();
  absl::StatusOr<std::string> bytes = model.ToBytes();
  ASSERT_TRUE(bytes.ok());
  absl::StatusOr<PerceptionModel> back = PerceptionModel::FromBytes(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->weights, model.weights);
  const auto& feats = fx.flights[0].segmented.node_features[0];
  EXPECT_EQ(back->forest.Predict(feats[0]).probabilities,
            model.forest.Predict(feats[0]).probabilities);
  EXPECT_EQ(PerceptionModel::FromBytes("DIGMAP-MODEL 1\nweights: 1 2\n").status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(PerceptionModel::FromBytes("nope").status().code(), absl::StatusCode::kDataLoss);
  const std::string old = absl::StrReplaceAll(
      *bytes, {{absl::StrCat("feature_version: ", classify::kFeatureVersion), "feature_version: 0"}});
  EXPECT_EQ(PerceptionModel::FromBytes(old).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST(PipelineTest, PreviousGroundsMustMatchTheGrid) {
  const Fixture& fx = GetFixture();
  const Layer wrong(3, 3, 0.0f);
  const Layer* prev[] = {&wrong};
  EXPECT_EQ(SegmentFlight(fx.dems[0], prev, fx.params).status().code(),
            absl::StatusCode::kInvalidArgument);
  const CancelToken cancelled;
  cancelled.Cancel();
  EXPECT_EQ(SegmentFlight(fx.dems[0], {}, fx.params, {}, cancelled).status().code(),
            absl::StatusCode::kCancelled);
}

TEST(PipelineTest, DefaultModelTrainsFromATinySite) {
  sim::SimConfig tiny = sim::SimConfig::Tiny();
  tiny.num_days = 3;
  TrainParams train = FastTraining();
  train.forest.num_trees = 10;
  absl::StatusOr<PerceptionModel> model = TrainOnSimulatedSite(tiny, {}, train);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->forest.info().num_trees, 10);
  EXPECT_GT(model->forest.info().num_training_samples, 10);
}

// A stored flight detected again from its DEM and the ground its upload computed gives the
// upload's detections exactly with the same model (cells, ids, boxes, classes), and with
// another model that model's own selection: the cut of a model whose votes differ.
TEST(PipelineTest, RedetectingOnTheStoredGroundRedoesTheSelection) {
  const Fixture& fx = GetFixture();
  absl::StatusOr<SegmentedFlight> day0 = SegmentFlight(fx.dems[0], {}, fx.params);
  ASSERT_TRUE(day0.ok()) << day0.status();
  const Layer* previous[] = {&day0->day_ground};
  absl::StatusOr<FlightPerception> uploaded =
      PerceiveFlight(fx.dems[1], previous, FoldModel(), fx.params);
  ASSERT_TRUE(uploaded.ok()) << uploaded.status();
  PerceptionWorkspace ws;
  SegmentedFlight segmented;
  absl::StatusOr<std::vector<Detection>> again = RedetectFlight(
      fx.dems[1], uploaded->segmented.ground, FoldModel(), fx.params, ws, segmented);
  ASSERT_TRUE(again.ok()) << again.status();
  ASSERT_EQ(again->size(), uploaded->detections.size());
  for (std::size_t i = 0; i < again->size(); ++i) {
    const Detection& a = (*again)[i];
    const Detection& b = uploaded->detections[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.object_class, b.object_class);
    EXPECT_EQ(a.confidence, b.confidence);
    EXPECT_EQ(a.footprint.cells, b.footprint.cells);
    EXPECT_EQ(a.box.center.x, b.box.center.x);
    EXPECT_EQ(a.box.yaw, b.box.yaw);
    EXPECT_EQ(a.max_height, b.max_height);
  }
  // A model that votes otherwise (unit weights, so eq. (1) cuts otherwise) picks its cut.
  PerceptionModel unit = FoldModel();
  unit.weights = classify::UnitClassWeights();
  unit.weights[ToIndex(ObjectClass::kNoise)] = 8.0;
  absl::StatusOr<std::vector<Detection>> other =
      RedetectFlight(fx.dems[1], uploaded->segmented.ground, unit, fx.params, ws, segmented);
  ASSERT_TRUE(other.ok()) << other.status();
  const std::vector<Detection> expected = DetectObjects(fx.dems[1], uploaded->segmented, unit,
                                                        fx.params);
  ASSERT_EQ(other->size(), expected.size());
  bool cut_differs = other->size() != uploaded->detections.size();
  for (std::size_t i = 0; i < other->size(); ++i) {
    EXPECT_EQ((*other)[i].footprint.cells, expected[i].footprint.cells);
    if (!cut_differs) {
      cut_differs = (*other)[i].footprint.cells != uploaded->detections[i].footprint.cells;
    }
  }
  EXPECT_TRUE(cut_differs) << "the weights must change the cut, or nothing is tested";
  Layer small(3, 3, 0.0f);
  EXPECT_EQ(RedetectFlight(fx.dems[1], small, FoldModel(), fx.params, ws, segmented)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

// Area labels: polygons are validated (vertex count, finite, inside the site, simple, with
// an area), their objects are the cells inside that stand > 0.5 m above the ground, and in
// the truth they replace the detections with more than half of their cells in them.
TEST(SiteTrainingTest, AreaLabelsValidateSegmentAndReplaceDetections) {
  const SiteGrid grid{"EPSG:6691", 1000.0, 2000.0, 1.0, 10, 10};  // x 1000..1010, y 2000..2010
  const Polygon square = {{1001, 2001}, {1004, 2001}, {1004, 2004}, {1001, 2004}};
  EXPECT_TRUE(ValidateAreaPolygon(grid, square).ok());
  EXPECT_TRUE(ValidateAreaPolygon(grid, {{1000, 2000}, {1010, 2000}, {1010, 2010}}).ok())
      << "vertices on the site's edge are inside";
  auto code = [&](const Polygon& p) { return ValidateAreaPolygon(grid, p).code(); };
  const auto bad = absl::StatusCode::kInvalidArgument;
  EXPECT_EQ(code({{1001, 2001}, {1004, 2001}}), bad);  // 2 vertices
  EXPECT_EQ(code({{1001, 2001}, {1004, 2004}, {1004, 2001}, {1001, 2004}}), bad);  // bow tie
  EXPECT_EQ(code({{1001, 2001}, {1002, 2002}, {1003, 2003}}), bad);  // collinear: no area
  EXPECT_EQ(code({{1001, 2001}, {1004, 2001}, {1004, 2001}, {1001, 2004}}), bad);  // repeated
  EXPECT_EQ(code({{1001, 2001}, {std::nan(""), 2001}, {1001, 2004}}), bad);
  EXPECT_EQ(code({{1001, 2001}, {1011, 2001}, {1001, 2004}}), bad);  // outside
  // A polygon whose edge passes through a vertex of another edge (touching itself).
  EXPECT_EQ(code({{1001, 2001}, {1005, 2001}, {1005, 2005}, {1003, 2001}, {1001, 2005}}), bad);
  Polygon many;
  for (int i = 0; i <= kMaxAreaLabelVertices; ++i) {
    const double a = 2 * std::numbers::pi * i / (kMaxAreaLabelVertices + 1);
    many.push_back({1005 + 4 * std::cos(a), 2005 + 4 * std::sin(a)});
  }
  EXPECT_EQ(code(many), bad);
  many.pop_back();
  EXPECT_TRUE(ValidateAreaPolygon(grid, many).ok());

  // A DEM 2 m high in rows 6-8 (the south half of the square), 0.4 m in row 7 col 2.
  LayeredRaster dem(grid);
  Layer& top = dem.Add(layers::kElevation, 0.0f);
  for (int r = 6; r <= 8; ++r) {
    for (int c = 1; c <= 3; ++c) top.at(r, c) = 2.0f;
  }
  top.at(7, 2) = 0.4f;
  const Layer ground(grid.rows, grid.cols, 0.0f);
  auto cells = AreaObjectCells(dem, ground, square);  // centres of rows 6-8, cols 1-3
  ASSERT_TRUE(cells.ok()) << cells.status();
  EXPECT_EQ(cells->size(), 8u) << "9 cells inside, one of them 0.4 m high";

  // Detection 1: 4 cells, 3 in the object (replaced); 2: 2 of 4 (half: kept); 3: none.
  std::vector<Detection> dets(3);
  dets[0].id = 1;
  dets[0].footprint.cells = {{6, 1}, {6, 2}, {6, 3}, {5, 3}};
  dets[1].id = 2;
  dets[1].footprint.cells = {{8, 3}, {8, 2}, {8, 4}, {8, 5}};
  dets[2].id = 3;
  dets[2].object_class = ObjectClass::kBackhoe;
  dets[2].footprint.cells = {{1, 1}};
  const AreaLabel truck{ObjectClass::kDumpTruck, square};
  auto objects = AreaObjects(dem, ground, std::span(&truck, 1));
  ASSERT_TRUE(objects.ok()) << objects.status();
  ASSERT_EQ(objects->size(), 1u);
  EXPECT_TRUE((*objects)[0].sample);
  EXPECT_EQ(DetectionsReplacedBy(dets, (*objects)[0]), std::vector<std::int64_t>{1});
  const std::pair<std::int64_t, ObjectClass> labels[] = {{2, ObjectClass::kNoise}};
  const FlightTruth truth = TruthFromLabels(dets, labels, *objects);
  ASSERT_EQ(truth.objects.size(), 3u);
  EXPECT_EQ(truth.objects[0].object_class, ObjectClass::kDumpTruck);
  EXPECT_EQ(truth.objects[0].cells.size(), 8u);
  EXPECT_EQ(truth.objects[1].object_class, ObjectClass::kNoise);  // detection 2, labelled
  EXPECT_EQ(truth.objects[2].object_class, ObjectClass::kBackhoe);  // 3, unlabelled: its own
  EXPECT_FALSE(truth.objects[2].sample);

  // Two overlapping areas: the later one takes the shared cells.
  const AreaLabel two[] = {truck, {ObjectClass::kSediment, {{1002, 2001}, {1004, 2001},
                                                            {1004, 2004}, {1002, 2004}}}};
  auto overlapping = AreaObjects(dem, ground, two);
  ASSERT_TRUE(overlapping.ok());
  EXPECT_EQ((*overlapping)[0].cells.size(), 3u);  // col 1 only
  EXPECT_EQ((*overlapping)[1].cells.size(), 5u);  // cols 2-3 less the low cell
}

// A truth object marked `sample` (an area label nobody's tree node matches) still becomes a
// training sample of its class, with the features of its own cells.
TEST(SiteTrainingTest, AreaObjectsAreTrainingSamplesEvenWhenNoNodeMatches) {
  const Fixture& fx = GetFixture();
  const LayeredRaster* dems[] = {&fx.dems[0]};
  FlightTruth truth = fx.flights[0].truth;
  // An object of one cell in a corner: no tree node matches it at IoU 0.5.
  truth.objects.push_back({ObjectClass::kPersonalVehicle, {{0, 0}}, true});
  auto labelled = SegmentLabelledDays(dems, std::span(&truth, 1), fx.params);
  ASSERT_TRUE(labelled.ok()) << labelled.status();
  ASSERT_EQ((*labelled)[0].object_features.size(), 1u);
  EXPECT_EQ((*labelled)[0].object_labels,
            std::vector<int>{ToIndex(ObjectClass::kPersonalVehicle)});
  auto unmarked = SegmentLabelledDays(dems, std::span(&fx.flights[0].truth, 1), fx.params);
  ASSERT_TRUE(unmarked.ok());
  EXPECT_TRUE((*unmarked)[0].object_features.empty());
}

// What to label next: a detection the trees split 0.5 / 0.5 ranks before one they agree on
// (1.0 / 0); labelled detections are left out; equal margins go by vote entropy.
TEST(LabellingTest, UncertainDetectionsRankFirst) {
  std::vector<Detection> dets(4);
  for (std::size_t i = 0; i < dets.size(); ++i) {
    dets[i].id = static_cast<std::int64_t>(i + 1);
    dets[i].probabilities.fill(0.0f);
    dets[i].footprint.cells = {{1, static_cast<int>(i)}};
  }
  dets[0].probabilities[ToIndex(ObjectClass::kDumpTruck)] = 1.0f;  // sure
  dets[1].probabilities[ToIndex(ObjectClass::kDumpTruck)] = 0.5f;  // split in two
  dets[1].probabilities[ToIndex(ObjectClass::kBackhoe)] = 0.5f;
  // Margin 0 too, but the other votes spread over three more classes: more disagreement.
  dets[2].probabilities[ToIndex(ObjectClass::kSediment)] = 0.3f;
  dets[2].probabilities[ToIndex(ObjectClass::kNoise)] = 0.3f;
  dets[2].probabilities[ToIndex(ObjectClass::kBackhoe)] = 0.2f;
  dets[2].probabilities[ToIndex(ObjectClass::kDumpTruck)] = 0.2f;
  dets[3].probabilities[ToIndex(ObjectClass::kNoise)] = 0.5f;  // labelled: left out
  dets[3].probabilities[ToIndex(ObjectClass::kSediment)] = 0.5f;
  const std::int64_t labelled[] = {4};
  const auto ranked = RankForLabelling(7, dets, labelled);
  ASSERT_EQ(ranked.size(), 3u);
  EXPECT_EQ(ranked[0].detection_id, 3);
  EXPECT_EQ(ranked[1].detection_id, 2);
  EXPECT_EQ(ranked[2].detection_id, 1);
  EXPECT_EQ(ranked[1].flight_id, 7);
  EXPECT_DOUBLE_EQ(ranked[1].margin, 0.0);
  EXPECT_NEAR(ranked[1].vote_entropy, std::log(2.0) / std::log(7.0), 1e-12);
  EXPECT_DOUBLE_EQ(ranked[1].expected_gain, 0.5);
  EXPECT_EQ(ranked[1].object_class, ObjectClass::kBackhoe);  // ties: the lower class index
  EXPECT_EQ(ranked[1].runner_up, ObjectClass::kDumpTruck);
  EXPECT_DOUBLE_EQ(ranked[2].margin, 1.0);
  EXPECT_DOUBLE_EQ(ranked[2].vote_entropy, 0.0);
  EXPECT_DOUBLE_EQ(ranked[2].expected_gain, 0.0);
  EXPECT_EQ(ranked[2].object_class, ObjectClass::kDumpTruck);
  EXPECT_NEAR(ranked[0].top_share, 0.3, 1e-6);
  EXPECT_EQ(ranked[0].num_cells, 1);
}

}  // namespace
}  // namespace digmap::pipeline
