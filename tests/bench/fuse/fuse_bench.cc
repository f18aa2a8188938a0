// Fusion benchmarks on a 16M-cell site with 30 days: one new day vs recomputing all days.
#include <benchmark/benchmark.h>

#include <memory>

#include "core/fuse/fused_map.h"
#include "core/fuse/semantic_regions.h"
#include "tests/bench/fuse/synthetic_days.h"

namespace digmap {
namespace {

constexpr int kSide = 4000;  // 4000 x 4000 = 16M cells (1 km x 1 km at 0.25 m)
constexpr int kDays = 30;

struct Fixture {
  bench::SyntheticSite site = bench::MakeSyntheticSite(kSide, kSide);
  std::vector<std::vector<Detection>> days;
  std::unique_ptr<fuse::FusedMap> map;  // the 30 days, fused
  Fixture() {
    for (int d = 0; d <= kDays; ++d) days.push_back(bench::MakeSyntheticDay(site, d));
    map = std::make_unique<fuse::FusedMap>(std::move(*fuse::FusedMap::Create(site.grid)));
    for (int d = 0; d < kDays; ++d) (void)map->AddDay(fuse::DayId{d}, d, days[d]);
  }
};

Fixture& F() {
  static Fixture* f = new Fixture;
  return *f;
}

// Adding the 31st day (its fields computed and added to the running sums); it is removed
// again outside the timing.
void BM_FusionAddOneDay(benchmark::State& state) {
  Fixture& f = F();
  for (auto _ : state) {
    const absl::Status st = f.map->AddDay(fuse::DayId{kDays}, kDays, f.days[kDays]);
    benchmark::DoNotOptimize(st);
    state.PauseTiming();
    (void)f.map->RemoveDay(fuse::DayId{kDays});
    state.ResumeTiming();
  }
  state.counters["objects"] = static_cast<double>(f.days[kDays].size());
  state.counters["stored_MiB"] = static_cast<double>(f.map->MemoryBytes()) / (1 << 20);
}
BENCHMARK(BM_FusionAddOneDay)->Unit(benchmark::kMillisecond)->Iterations(10);

// Deleting a day (subtracting its stored fields), re-adding outside the timing.
void BM_FusionRemoveOneDay(benchmark::State& state) {
  Fixture& f = F();
  for (auto _ : state) {
    const absl::Status st = f.map->RemoveDay(fuse::DayId{3});
    benchmark::DoNotOptimize(st);
    state.PauseTiming();
    (void)f.map->AddDay(fuse::DayId{3}, 3, f.days[3]);
    state.ResumeTiming();
  }
}
BENCHMARK(BM_FusionRemoveOneDay)->Unit(benchmark::kMillisecond)->Iterations(10);

// Baseline: recomputing every day's fields from the detections (31 days).
void BM_FusionRecomputeAllDays(benchmark::State& state) {
  Fixture& f = F();
  for (auto _ : state) {
    auto m = fuse::FusedMap::Create(f.site.grid);
    for (int d = 0; d <= kDays; ++d) (void)m->AddDay(fuse::DayId{d}, d, f.days[d]);
    benchmark::DoNotOptimize(m->num_days());
  }
}
BENCHMARK(BM_FusionRecomputeAllDays)->Unit(benchmark::kMillisecond)->Iterations(2);

// Snapshot + regions of every class (what a server does once after an upload).
void BM_BuildSemanticMap(benchmark::State& state) {
  Fixture& f = F();
  std::size_t regions = 0;
  for (auto _ : state) {
    auto sm = fuse::BuildSemanticMap(*f.map);
    regions = sm->regions.size();
    benchmark::DoNotOptimize(regions);
  }
  state.counters["regions"] = static_cast<double>(regions);
}
BENCHMARK(BM_BuildSemanticMap)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace digmap

BENCHMARK_MAIN();
