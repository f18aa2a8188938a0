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

// One day of the default site (200 x 150 m) with families (object, terrain, sensor); a sensor
// family flies at 100 pts/m^2. pulses/s counts the nominal pulses (density x site area).
void BM_SimDayFamilies(benchmark::State& state) {
  SimConfig cfg = SimConfig::Default();
  cfg.object_family = static_cast<int>(state.range(0));
  cfg.terrain_family = static_cast<int>(state.range(1));
  cfg.sensor_family = static_cast<int>(state.range(2));
  if (cfg.sensor_family != 0) cfg.density_pts_m2 = 100.0;
  auto sim = SiteSimulator::Create(cfg);
  if (!sim.ok()) {
    state.SkipWithError("Create failed");
    return;
  }
  DayFlight flight;
  (void)sim->DayInto(0, &flight);
  std::int64_t cells = 0;
  double pulses = 0.0;
  int day = 1;
  for (auto _ : state) {
    if (!sim->DayInto(day, &flight).ok()) state.SkipWithError("DayInto failed");
    day = 1 + day % (cfg.num_days - 1);
    cells += sim->site().grid.num_cells();
    if (cfg.sensor_family != 0) pulses += 100.0 * cfg.width_m * cfg.height_m;
  }
  state.counters["cells/s"] =
      benchmark::Counter(static_cast<double>(cells), benchmark::Counter::kIsRate);
  if (pulses > 0)
    state.counters["pulses/s"] = benchmark::Counter(pulses, benchmark::Counter::kIsRate);
}

BENCHMARK(BM_SimCreate)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimDayFamilies)
    ->Args({1, 0, 0})
    ->Args({1, 1, 0})
    ->Args({1, 1, 1})
    ->Args({2, 2, 2})
    ->Args({3, 3, 3})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimCreate)->Arg(2)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimDay)->Args({0, 0})->Args({1, 0})->Args({1, 1})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimDay)->Args({2, 0})->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimDayInto)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimDayInto)->Arg(2)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace digmap::sim

BENCHMARK_MAIN();
