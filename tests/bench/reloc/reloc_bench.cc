// One relocalization step on maps of 100 to 50,000 nodes: grid-indexed vs all-pairs search.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <random>

#include "core/reloc/semantic_map.h"
#include "core/reloc/tracker.h"

namespace digmap::reloc {
namespace {

// A site with one node per 400 m^2 (about 20 m apart), 8 categories in equal shares, and a
// drive of 256 steps of 2 m across its middle with the true nearest left/right node
// observed (60 m range). Built once per size.
struct Scenario {
  std::shared_ptr<const RelocMap> map;
  std::vector<Observation> observations;
  Odometry odometry{2.0, 0.0, 0.0};
};

const Scenario& GetScenario(int n) {
  static std::map<int, Scenario> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  Scenario sc;
  const double side = std::sqrt(400.0 * n);
  std::mt19937_64 rng(1234 + n);
  std::uniform_real_distribution<double> u(0.0, side);
  const char* cats[] = {"sediment",    "backhoe", "dump_truck", "construction_material",
                        "site_office", "toilet",  "pole",       "personal_vehicle"};
  NodeMap m;
  for (int i = 0; i < n; ++i) (void)m.AddNode(cats[i % 8], {4e5 + u(rng), 4e6 + u(rng)});
  const double y = 4e6 + 0.5 * side;
  const double x0 = 4e5 + 0.5 * side - 256.0;
  for (int k = 0; k < 256; ++k) {
    const TraversalPose pose{{x0 + 2.0 * k, y}, 0.0};
    const SideNodes s = NearestSideNodes(m, pose, 60.0);
    Observation o;
    if (s.left >= 0)
      o.left = SideObservation{m.CategoryName(m.nodes()[s.left].category), s.left_distance};
    if (s.right >= 0)
      o.right = SideObservation{m.CategoryName(m.nodes()[s.right].category), s.right_distance};
    sc.observations.push_back(o);
  }
  sc.map = *RelocMap::Create(std::move(m));
  return cache.emplace(n, std::move(sc)).first->second;
}

void RunSteps(benchmark::State& state, PairSearch search, bool spawn_every_step,
              RepeatUpdate update = RepeatUpdate::kFilter) {
  const Scenario& sc = GetScenario(static_cast<int>(state.range(0)));
  TrackerParams params;
  params.update = update;
  params.candidates().pair_search = search;
  params.candidates().spawn_every_step = spawn_every_step;
  auto tracker = *RelocTracker::Create(sc.map, params);
  std::size_t k = 0;
  double candidates = 0, kept = 0, checked = 0, steps = 0;
  for (auto _ : state) {
    if (k == sc.observations.size()) {
      tracker.Reset();
      k = 0;
    }
    auto r = tracker.Step(k == 0 ? std::nullopt : std::optional<Odometry>(sc.odometry),
                          sc.observations[k]);
    benchmark::DoNotOptimize(r);
    candidates += r->num_candidates;
    kept += static_cast<double>(r->pairs_kept);
    checked += static_cast<double>(r->pairs_checked);
    ++steps;
    ++k;
  }
  state.counters["candidates"] = candidates / steps;
  state.counters["pairs_kept"] = kept / steps;
  state.counters["pairs_checked"] = checked / steps;
  state.SetComplexityN(state.range(0));
}

// The paper's rule: every step spawns candidates from every fitting pair of the map.
void BM_StepIndexed(benchmark::State& state) { RunSteps(state, PairSearch::kIndexed, true); }
void BM_StepAllPairs(benchmark::State& state) { RunSteps(state, PairSearch::kAllPairs, true); }
// Tracking mode (spawn only when no candidate is left): pairs looked up around candidates.
void BM_TrackIndexed(benchmark::State& state) { RunSteps(state, PairSearch::kIndexed, false); }
void BM_TrackAllPairs(benchmark::State& state) { RunSteps(state, PairSearch::kAllPairs, false); }
// The mean-merge update the filter replaced, tracking mode, grid index.
void BM_TrackIndexedMeanMerge(benchmark::State& state) {
  RunSteps(state, PairSearch::kIndexed, false, RepeatUpdate::kMeanMerge);
}

// Maps of 100 to 50,000 nodes, microseconds, with the fitted growth.
void MapSizes(benchmark::internal::Benchmark* b) {
  for (int n : {100, 1000, 10000, 50000}) b->Arg(n);
  b->Unit(benchmark::kMicrosecond)->Complexity();
}

BENCHMARK(BM_StepIndexed)->Apply(MapSizes);
BENCHMARK(BM_StepAllPairs)->Apply(MapSizes);
BENCHMARK(BM_TrackIndexed)->Apply(MapSizes);
BENCHMARK(BM_TrackAllPairs)->Apply(MapSizes);
BENCHMARK(BM_TrackIndexedMeanMerge)->Apply(MapSizes);

}  // namespace
}  // namespace digmap::reloc

BENCHMARK_MAIN();
