// Benchmarks: features + forest classification per object, and the whole per-flight
// perception chain (ground -> detections) on 4M- and 16M-cell simulated DEMs.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <map>

#include "core/classify/features.h"
#include "core/classify/forest.h"
#include "core/pipeline/perception.h"
#include "clients/simdata/default_models.h"
#include "core/pipeline/training.h"
#include "core/sim/site_simulator.h"

namespace digmap {
namespace {

// The default model (100 trees, trained on SimConfig::Default()), built once.
const pipeline::PerceptionModel& Model() {
  static const pipeline::PerceptionModel* m = [] {
    absl::StatusOr<pipeline::PerceptionModel> model = simdata::TrainOnSimulatedSite(sim::SimConfig::Default());
    if (!model.ok()) {
      std::fprintf(stderr, "TrainOnSimulatedSite: %s\n", std::string(model.status().message()).c_str());
      std::abort();
    }
    return new pipeline::PerceptionModel(*std::move(model));
  }();
  return *m;
}

struct Objects {
  LayeredRaster dem;
  pipeline::SegmentedFlight flight;
};

const Objects& DayObjects() {
  static const Objects* o = [] {
    auto* out = new Objects;
    sim::SimConfig c = sim::SimConfig::Default();
    auto s = sim::SiteSimulator::Create(c);
    auto day = s->Day(0);
    out->dem = std::move(day->dem);
    out->flight = *pipeline::SegmentFlight(out->dem, {}, pipeline::PerceptionParams());
    return out;
  }();
  return *o;
}

// One object = one cluster (the tree's root): features from the DEM, then 100-tree votes.
void BM_FeaturesAndClassifyPerObject(benchmark::State& state) {
  const Objects& o = DayObjects();
  const pipeline::PerceptionModel& model = Model();
  absl::StatusOr<classify::DemView> view = classify::DemView::Create(o.dem, o.flight.ground);
  std::size_t i = 0, cells = 0;
  for (auto _ : state) {
    const auto& cl = o.flight.clusters[i++ % o.flight.clusters.size()];
    absl::StatusOr<classify::FeatureVector> f = classify::ComputeObjectFeatures(*view, cl.cells);
    benchmark::DoNotOptimize(model.forest.Predict(*f));
    cells += cl.cells.size();
  }
  state.counters["cells_per_object"] =
      static_cast<double>(cells) / static_cast<double>(state.iterations());
  state.SetLabel("per object (us in Time)");
}
BENCHMARK(BM_FeaturesAndClassifyPerObject)->Unit(benchmark::kMicrosecond);

void BM_FeaturesOnlyPerObject(benchmark::State& state) {
  const Objects& o = DayObjects();
  absl::StatusOr<classify::DemView> view = classify::DemView::Create(o.dem, o.flight.ground);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& cl = o.flight.clusters[i++ % o.flight.clusters.size()];
    benchmark::DoNotOptimize(classify::ComputeObjectFeatures(*view, cl.cells));
  }
}
BENCHMARK(BM_FeaturesOnlyPerObject)->Unit(benchmark::kMicrosecond);

void BM_ClassifyOnlyPerObject(benchmark::State& state) {
  const Objects& o = DayObjects();
  const pipeline::PerceptionModel& model = Model();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& f = o.flight.node_features[i++ % o.flight.node_features.size()][0];
    benchmark::DoNotOptimize(model.forest.Predict(f));
  }
}
BENCHMARK(BM_ClassifyOnlyPerObject)->Unit(benchmark::kMicrosecond);

// A simulated site of side_m x side_m metres (0.25 m cells): 500 m = 4M, 1000 m = 16M cells.
const LayeredRaster& BigDem(int side_m) {
  static std::map<int, LayeredRaster>* dems = new std::map<int, LayeredRaster>;
  auto it = dems->find(side_m);
  if (it != dems->end()) return it->second;
  sim::SimConfig c = sim::SimConfig::Large();
  c.width_m = c.height_m = side_m;
  c.num_days = 1;
  auto s = sim::SiteSimulator::Create(c);
  auto day = s->Day(0);
  if (!day.ok()) std::abort();
  return dems->emplace(side_m, std::move(day->dem)).first->second;
}

void BM_PerceiveFlight(benchmark::State& state) {
  const LayeredRaster& dem = BigDem(static_cast<int>(state.range(0)));
  const pipeline::PerceptionModel& model = Model();
  double seg = 0, cls = 0, gnd = 0, clu = 0, trees = 0, feat = 0;
  std::size_t detections = 0, nodes = 0;
  // Buffers reused across flights as a server would (the first call pays the page faults;
  // it runs before the timed loop).
  pipeline::PerceptionWorkspace ws;
  pipeline::FlightPerception perception;
  const pipeline::FlightPerception* p = &perception;
  if (absl::Status st = pipeline::PerceiveFlight(dem, {}, model, {}, ws, perception); !st.ok()) {
    state.SkipWithError(std::string(st.message()).c_str());
    return;
  }
  for (auto _ : state) {
    if (absl::Status st = pipeline::PerceiveFlight(dem, {}, model, {}, ws, perception);
        !st.ok()) {
      state.SkipWithError(std::string(st.message()).c_str());
      return;
    }
    seg += p->seconds_segment;
    cls += p->seconds_classify;
    gnd += p->segmented.seconds_ground;
    clu += p->segmented.seconds_clusters;
    trees += p->segmented.seconds_trees;
    feat += p->segmented.seconds_features;
    detections = p->detections.size();
    nodes = 0;
    for (const auto& t : p->segmented.trees) nodes += t.nodes.size();
  }
  const double n = static_cast<double>(state.iterations());
  const double cells = static_cast<double>(dem.grid().num_cells());
  state.counters["cells"] = cells;
  state.counters["detections"] = static_cast<double>(detections);
  state.counters["segment_s"] = seg / n;
  state.counters["classify_s"] = cls / n;
  state.counters["ns_per_cell"] = (seg + cls) / n / cells * 1e9;
  state.counters["ground_s"] = gnd / n;
  state.counters["clusters_s"] = clu / n;
  state.counters["trees_s"] = trees / n;
  state.counters["features_s"] = feat / n;
  state.counters["tree_nodes"] = static_cast<double>(nodes);
}
BENCHMARK(BM_PerceiveFlight)->Arg(500)->Arg(1000)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace digmap

BENCHMARK_MAIN();
