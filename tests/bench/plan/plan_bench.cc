// Planning benchmarks on 4000 x 4000 cells: parking query, A* corner to corner vs a plain
// binary-heap A* and Dijkstra.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <queue>

#include "core/plan/astar.h"
#include "core/plan/parking.h"
#include "tests/bench/plan/plan_scene.h"

namespace digmap {
namespace {

constexpr int kSide = 4000;

bench::PlanScene& Scene() {
  static bench::PlanScene* s = bench::MakePlanScene(kSide).release();
  return *s;
}

// Textbook A*: std::priority_queue, fresh per-call vectors (double g, int parents), bounds
// checks per neighbour. Same graph and edge costs as plan::AStar.
double PlainAStar(const plan::Costmap& cm, CellIndex s, CellIndex t, std::int64_t& expansions) {
  const SiteGrid& g = cm.grid();
  const std::size_t n = static_cast<std::size_t>(g.num_cells());
  std::vector<double> gcost(n, std::numeric_limits<double>::infinity());
  std::vector<std::int32_t> parent(n, -1);
  std::vector<std::uint8_t> closed(n, 0);
  using QE = std::pair<double, std::int64_t>;
  std::priority_queue<QE, std::vector<QE>, std::greater<>> open;
  const double cs = g.cell_size;
  auto h = [&](CellIndex c) {
    const double dr = std::abs(c.row - t.row), dc = std::abs(c.col - t.col);
    return cs * (std::max(dr, dc) + (M_SQRT2 - 1) * std::min(dr, dc));
  };
  gcost[g.LinearIndex(s)] = 0;
  open.push({h(s), g.LinearIndex(s)});
  expansions = 0;
  while (!open.empty()) {
    const auto [f, i] = open.top();
    open.pop();
    if (closed[i]) continue;
    closed[i] = 1;
    const CellIndex u = g.FromLinear(i);
    if (u == t) return gcost[i];
    ++expansions;
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        if (!dr && !dc) continue;
        const CellIndex v{u.row + dr, u.col + dc};
        if (!g.Contains(v) || cm.IsLethal(v)) continue;
        const std::int64_t j = g.LinearIndex(v);
        if (closed[j]) continue;
        const double ng = gcost[i] + (dr && dc ? M_SQRT2 : 1.0) * cs * 0.5 * (cm.Cost(u) + cm.Cost(v));
        if (ng < gcost[j]) {
          gcost[j] = ng;
          parent[j] = static_cast<std::int32_t>(i);
          open.push({ng + h(v), j});
        }
      }
  }
  return -1;
}

const CellIndex kStart{2, 2};
const CellIndex kGoal{kSide - 3, kSide - 3};

void RunOptimized(benchmark::State& state, plan::CostMode mode, double hw, bool fresh) {
  bench::PlanScene& s = Scene();
  plan::PlannerWorkspace ws;
  plan::SearchOptions opt;
  opt.mode = mode;
  opt.heuristic_weight = hw;
  if (!fresh) (void)plan::AStar(*s.costmap, kStart, kGoal, ws, opt);  // warm the workspace
  std::int64_t expansions = 0;
  double cost = 0, total_ns = 0;
  for (auto _ : state) {
    plan::PlannerWorkspace fresh_ws;
    const auto t0 = std::chrono::steady_clock::now();
    auto r = plan::AStar(*s.costmap, kStart, kGoal, fresh ? fresh_ws : ws, opt);
    total_ns += std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    if (!r.ok()) {
      state.SkipWithError(std::string(r.status().message()).c_str());
      return;
    }
    expansions = r->expansions;
    cost = r->cost;
  }
  state.counters["expansions"] = static_cast<double>(expansions);
  state.counters["ns_per_expansion"] =
      total_ns / static_cast<double>(state.iterations()) / static_cast<double>(expansions);
  state.counters["cost"] = cost;
}

void BM_AStarSemantic(benchmark::State& state) { RunOptimized(state, plan::CostMode::kSemantic, 1.0, false); }

// The same search on a 1000 x 1000 scene (buffers fit in cache better): per-expansion cost
// without most of the memory stalls.
void BM_AStarSemantic1000(benchmark::State& state) {
  static bench::PlanScene* small = bench::MakePlanScene(1000).release();
  plan::PlannerWorkspace ws;
  const CellIndex s{2, 2}, t{997, 997};
  (void)plan::AStar(*small->costmap, s, t, ws);
  std::int64_t expansions = 0;
  double total_ns = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = plan::AStar(*small->costmap, s, t, ws);
    total_ns += std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    expansions = r->expansions;
  }
  state.counters["expansions"] = static_cast<double>(expansions);
  state.counters["ns_per_expansion"] =
      total_ns / static_cast<double>(state.iterations()) / static_cast<double>(expansions);
}
BENCHMARK(BM_AStarSemantic1000)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK(BM_AStarSemantic)->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_AStarObstacleOnly(benchmark::State& state) {
  RunOptimized(state, plan::CostMode::kObstacleOnly, 1.0, false);
}
BENCHMARK(BM_AStarObstacleOnly)->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_AStarSemanticFreshWorkspace(benchmark::State& state) {
  RunOptimized(state, plan::CostMode::kSemantic, 1.0, true);
}
BENCHMARK(BM_AStarSemanticFreshWorkspace)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_DijkstraSemantic(benchmark::State& state) { RunOptimized(state, plan::CostMode::kSemantic, 0.0, false); }
BENCHMARK(BM_DijkstraSemantic)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_PlainBinaryHeapAStar(benchmark::State& state) {
  bench::PlanScene& s = Scene();
  std::int64_t expansions = 0;
  double cost = 0, total_ns = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    cost = PlainAStar(*s.costmap, kStart, kGoal, expansions);
    total_ns += std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
  }
  state.counters["expansions"] = static_cast<double>(expansions);
  state.counters["ns_per_expansion"] =
      total_ns / static_cast<double>(state.iterations()) / static_cast<double>(expansions);
  state.counters["cost"] = cost;
}
BENCHMARK(BM_PlainBinaryHeapAStar)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_ParkingQuery(benchmark::State& state) {
  bench::PlanScene& s = Scene();
  plan::ParkingRequest q;
  q.vehicle = {ObjectClass::kDumpTruck, 8.0, 2.5, 0.5};
  q.start = s.site.grid.CellCenter(kStart);
  int poses = 0, candidates = 0;
  for (auto _ : state) {
    auto r = plan::SuggestParking(*s.costmap, *s.semantic, q);
    poses = static_cast<int>(r->poses.size());
    candidates = r->candidates;
    benchmark::DoNotOptimize(poses);
  }
  state.counters["poses"] = poses;
  state.counters["candidates"] = candidates;
  state.counters["regions"] = static_cast<double>(s.semantic->RegionsOf(ObjectClass::kDumpTruck).size());
}
BENCHMARK(BM_ParkingQuery)->Unit(benchmark::kMillisecond)->Iterations(20)->Repetitions(5)->ReportAggregatesOnly(true);

void BM_CostmapBuild(benchmark::State& state) {
  bench::PlanScene& s = Scene();
  for (auto _ : state) {
    auto cm = plan::Costmap::Build(s.site.grid, {&s.objects, 0.5f, nullptr}, s.semantic.get(), {});
    benchmark::DoNotOptimize(cm.ok());
  }
}
BENCHMARK(BM_CostmapBuild)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace
}  // namespace digmap

BENCHMARK_MAIN();
