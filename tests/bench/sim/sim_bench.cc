// Generation speed of the site simulator (cells per second) for the three presets.
#include <benchmark/benchmark.h>

#include "core/sim/site_simulator.h"

namespace digmap::sim {
namespace {

SimConfig Preset(int which) {
  switch (which) {
    case 0:
      return SimConfig::Tiny();
    case 1:
      return SimConfig::Default();
    default:
      return SimConfig::Large();
  }
}

// Site creation (layout + terrain).
void BM_SimCreate(benchmark::State& state) {
  const SimConfig cfg = Preset(static_cast<int>(state.range(0)));
  std::int64_t cells = 0;
  for (auto _ : state) {
    auto sim = SiteSimulator::Create(cfg);
    benchmark::DoNotOptimize(sim);
    cells += sim->site().grid.num_cells();
  }
  state.counters["cells/s"] =
      benchmark::Counter(static_cast<double>(cells), benchmark::Counter::kIsRate);
}

// One day: ground, objects, sensor model and ground truth.
void BM_SimDay(benchmark::State& state) {
  SimConfig cfg = Preset(static_cast<int>(state.range(0)));
  cfg.with_ortho = state.range(1) != 0;
  auto sim = SiteSimulator::Create(cfg);
  std::int64_t cells = 0, objects = 0;
  int day = 0;
  for (auto _ : state) {
    auto f = sim->Day(day);
    day = (day + 1) % cfg.num_days;
    objects += static_cast<std::int64_t>(f->truth.objects.size());
    cells += sim->site().grid.num_cells();
    benchmark::DoNotOptimize(f);
  }
  state.counters["cells/s"] =
      benchmark::Counter(static_cast<double>(cells), benchmark::Counter::kIsRate);
  state.counters["objects/day"] =
      benchmark::Counter(static_cast<double>(objects), benchmark::Counter::kAvgIterations);
}

// One day into reused buffers (DayInto): the steady state of a long run.
void BM_SimDayInto(benchmark::State& state) {
  SimConfig cfg = Preset(static_cast<int>(state.range(0)));
  auto sim = SiteSimulator::Create(cfg);
  DayFlight flight;
  (void)sim->DayInto(0, &flight);  // warm the buffers
  std::int64_t cells = 0;
  int day = 1 % cfg.num_days;
  for (auto _ : state) {
    if (!sim->DayInto(day, &flight).ok()) state.SkipWithError("DayInto failed");
    day = (day + 1) % cfg.num_days;
    cells += sim->site().grid.num_cells();
  }
  state.counters["cells/s"] =
      benchmark::Counter(static_cast<double>(cells), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_SimCreate)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimCreate)->Arg(2)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimDay)->Args({0, 0})->Args({1, 0})->Args({1, 1})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimDay)->Args({2, 0})->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimDayInto)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimDayInto)->Arg(2)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace digmap::sim

BENCHMARK_MAIN();
