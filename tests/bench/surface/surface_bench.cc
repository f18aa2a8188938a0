// Colour+depth classifier: training and classification per cell on a 4M-cell orthophoto.
#include <benchmark/benchmark.h>

#include <random>

#include "core/sim/site_simulator.h"
#include "core/surface/colour_depth.h"

namespace digmap::surface {
namespace {

const std::vector<std::string> kNames = {"soil",    "road",     "vegetation", "building",
                                         "vehicle", "material", "sediment",   "other"};

// A 2000 x 2000 image tiled from the simulator's day 0 orthophoto (with its heights above
// the true ground and its surface truth), so the colours and heights are the site's.
struct Scene {
  int rows = 2000, cols = 2000;
  std::vector<std::uint8_t> rgb, labels;
  Layer height{2000, 2000};
  [[nodiscard]] ColourDepthImage View() const { return {rows, cols, rgb, &height}; }
};

const Scene& GetScene() {
  static const Scene scene = [] {
    sim::SimConfig cfg = sim::SimConfig::Default();
    cfg.with_ortho = true;
    auto s = sim::SiteSimulator::Create(cfg);
    auto day = s->Day(0);
    const sim::Orthophoto& o = *day->ortho;
    const Layer& top = day->dem.at("max");
    Scene sc;
    sc.rgb.resize(3 * static_cast<std::size_t>(sc.rows) * sc.cols);
    sc.labels.resize(static_cast<std::size_t>(sc.rows) * sc.cols);
    for (int r = 0; r < sc.rows; ++r) {
      for (int c = 0; c < sc.cols; ++c) {
        const int sr = r % o.rows, scol = c % o.cols;
        const std::size_t si = static_cast<std::size_t>(sr) * o.cols + scol;
        const std::size_t di = static_cast<std::size_t>(r) * sc.cols + c;
        for (int b = 0; b < 3; ++b) sc.rgb[3 * di + b] = o.rgb[3 * si + b];
        sc.labels[di] = o.surface[si];
        sc.height.data()[di] = top.data()[si] - day->truth.ground.data()[si];
      }
    }
    return sc;
  }();
  return scene;
}

void BM_Train(benchmark::State& state) {
  const Scene& sc = GetScene();
  ColourDepthParams p;
  p.grid_cells = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto c = *ColourDepthClassifier::Create(p, kNames);
    benchmark::DoNotOptimize(c.Train(sc.View(), sc.labels));
  }
  state.counters["ns_per_cell"] = benchmark::Counter(
      static_cast<double>(sc.labels.size()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_Classify(benchmark::State& state) {
  const Scene& sc = GetScene();
  ColourDepthParams p;
  p.grid_cells = static_cast<int>(state.range(0));
  auto c = *ColourDepthClassifier::Create(p, kNames);
  (void)c.Train(sc.View(), sc.labels);
  for (auto _ : state) {
    auto out = c.Classify(sc.View());
    benchmark::DoNotOptimize(out);
  }
  state.counters["ns_per_cell"] = benchmark::Counter(
      static_cast<double>(sc.labels.size()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

BENCHMARK(BM_Train)->Arg(16)->Arg(64)->Arg(128)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Classify)->Arg(16)->Arg(64)->Arg(128)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace digmap::surface

BENCHMARK_MAIN();
