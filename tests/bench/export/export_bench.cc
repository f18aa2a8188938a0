// Export sizes and times on a simulated 500 x 500 m site at 0.25 m (2000 x 2000 = 4M cells,
// one day): GeoTIFF (plain / COG, DEFLATE / ZSTD / none) of the DEM's mean height and of the
// label raster, GeoPackage / GeoJSON of the day's semantic regions, nav2 YAML + PGM. Files
// are encoded in memory (/vsimem/), so times leave the disk out; "bytes" is the file size.
#include <benchmark/benchmark.h>

#include "core/export/feature_writer.h"
#include "core/export/geotiff_writer.h"
#include "core/export/nav2_map.h"
#include "core/fuse/semantic_regions.h"
#include "core/sim/site_simulator.h"

namespace digmap::exporting {
namespace {

struct Site {
  sim::DayFlight day;
  std::vector<fuse::SemanticRegion> regions;
};

const Site& TheSite() {
  static const Site* site = [] {
    sim::SimConfig c;
    c.width_m = 500.0;
    c.height_m = 500.0;
    c.num_days = 1;
    auto s = sim::SiteSimulator::Create(c);
    auto* out = new Site{*s->Day(0), {}};
    // Regions of every class from the truth labels (potential 1 on the class's cells).
    const Layer& labels = out->day.truth.labels;
    for (ObjectClass cls : kAllObjectClasses) {
      Layer f(labels.rows(), labels.cols(), 0.0f);
      for (std::int64_t i = 0; i < labels.size(); ++i)
        if (labels.data()[i] == static_cast<float>(ToIndex(cls))) f.data()[i] = 1.0f;
      auto regs = fuse::ExtractRegions(out->day.dem.grid(), fuse::FusedField::FromLayer(f), cls);
      if (regs.ok())
        for (auto& r : *regs) out->regions.push_back(std::move(r));
    }
    return out;
  }();
  return *site;
}

// range(0): 0 = mean height, 1 = labels; range(1): 0 plain DEFLATE, 1 COG DEFLATE,
// 2 plain ZSTD, 3 COG ZSTD, 4 plain uncompressed.
void BM_GeoTiff(benchmark::State& state) {
  const Site& s = TheSite();
  const Layer& layer = state.range(0) == 0 ? s.day.dem.at(layers::kMean) : s.day.truth.labels;
  GeoTiffOptions o;
  const int mode = static_cast<int>(state.range(1));
  o.cog = mode == 1 || mode == 3;
  o.compress = mode == 4 ? "NONE" : (mode >= 2 ? "ZSTD" : "DEFLATE");
  o.overview_resampling = state.range(0) == 0 ? "AVERAGE" : "NEAREST";
  std::size_t bytes = 0;
  for (auto _ : state) {
    auto out = EncodeFloatGeoTiff(s.day.dem.grid(), {&layer}, {"value"}, o);
    if (!out.ok()) {
      state.SkipWithError(std::string(out.status().message()).c_str());
      return;
    }
    bytes = out->size();
  }
  state.counters["bytes"] = static_cast<double>(bytes);
  state.counters["cells"] = static_cast<double>(layer.size());
}
BENCHMARK(BM_GeoTiff)
    ->ArgsProduct({{0, 1}, {0, 1, 2, 3, 4}})
    ->ArgNames({"labels", "mode"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

// range(0): 0 GeoPackage, 1 GeoJSON (WGS 84).
void BM_Regions(benchmark::State& state) {
  const Site& s = TheSite();
  FeatureSet f;
  f.grid = s.day.dem.grid();
  f.regions = s.regions;
  VectorOptions o;
  o.layers = {FeatureLayer::kRegions};
  if (state.range(0) == 1) o.format = VectorFormat::kGeoJson;
  std::size_t bytes = 0;
  for (auto _ : state) {
    auto out = EncodeFeatures(f, o);
    if (!out.ok()) {
      state.SkipWithError(std::string(out.status().message()).c_str());
      return;
    }
    bytes = out->size();
  }
  state.counters["bytes"] = static_cast<double>(bytes);
  state.counters["regions"] = static_cast<double>(s.regions.size());
}
BENCHMARK(BM_Regions)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("geojson")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

// Occupancy (object cells of the truth labels) as nav2 YAML + PGM.
void BM_Nav2Map(benchmark::State& state) {
  const Site& s = TheSite();
  const Layer& labels = s.day.truth.labels;
  OccupancyMap map{s.day.dem.grid(),
                   std::vector<std::int8_t>(static_cast<std::size_t>(labels.size()))};
  for (std::int64_t i = 0; i < labels.size(); ++i)
    map.data[static_cast<std::size_t>(i)] = IsMissing(labels.data()[i]) ? 0 : 100;
  std::size_t bytes = 0;
  for (auto _ : state) {
    auto out = EncodeNav2Map(map, "site.pgm");
    if (!out.ok()) {
      state.SkipWithError(std::string(out.status().message()).c_str());
      return;
    }
    bytes = out->pgm.size() + out->yaml.size();
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_Nav2Map)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace digmap::exporting

BENCHMARK_MAIN();
