// Perception benchmarks: ns/cell per stage and for the chain (ground -> subcluster trees) on
// 4M / 16M-cell synthetic DEMs, peak memory, and PCL's APMF ground filter as a baseline.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/ground/dem_layers.h"
#include "core/ground/ground.h"
#include "core/segment/clusters.h"
#include "core/segment/subclusters.h"
#include "tests/bench/perception/pcl_baseline.h"

namespace digmap::bench {
namespace {

constexpr double kCell = 0.25;

std::uint64_t Mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
double Unit(std::uint64_t x) { return static_cast<double>(Mix(x) >> 11) * 0x1.0p-53; }

// A synthetic site: rolling terrain (< 10 deg), +-3 cm noise, boxes 1-4 m high of 2-10 m,
// some pairs touching through a low seam, in the paper's 3-band alternate-row format.
struct SynthSite {
  SiteGrid grid;
  LayeredRaster dem;
  Layer truth_ground;
  std::vector<std::uint8_t> object;  // 1 = a box covers the cell
};

std::unique_ptr<SynthSite> MakeSite(int rows, int cols) {
  auto site = std::make_unique<SynthSite>();
  site->grid.rows = rows;
  site->grid.cols = cols;
  site->grid.cell_size = kCell;
  site->dem = LayeredRaster(site->grid);
  Layer surf(rows, cols);
  site->truth_ground.Reset(rows, cols);
  site->object.assign(static_cast<std::size_t>(rows) * cols, 0);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double x = c * kCell, y = (rows - r) * kCell;
      const double g =
          2.0 * std::sin(x / 37.0) + 1.5 * std::cos(y / 53.0) + 0.8 * std::sin((x + y) / 17.0);
      site->truth_ground.at(r, c) = static_cast<float>(g);
      surf.at(r, c) = static_cast<float>(g);
    }
  }
  const int block = 48;
  std::uint64_t k = 1;
  for (int br = 0; br + block <= rows; br += block) {
    for (int bc = 0; bc + block <= cols; bc += block) {
      if (Unit(++k) < 0.5) continue;
      const int h = 8 + static_cast<int>(Unit(++k) * 16), w = 8 + static_cast<int>(Unit(++k) * 16);
      const int r0 = br + 4 + static_cast<int>(Unit(++k) * (block - 8 - h) / 2);
      const int c0 = bc + 4;
      const float height = static_cast<float>(1.0 + 3.0 * Unit(++k));
      const bool pair = Unit(++k) < 0.3 && 2 * w + 1 <= block - 8;
      const int cols_total = pair ? 2 * w + 1 : w;
      const float height2 = static_cast<float>(1.0 + 3.0 * Unit(++k));
      for (int r = r0; r < r0 + h; ++r) {
        for (int c = c0; c < c0 + cols_total; ++c) {
          const float hh = c < c0 + w ? height : (c == c0 + w ? 0.6f : height2);
          surf.at(r, c) = site->truth_ground.at(r, c) + hh;
          site->object[static_cast<std::size_t>(r) * cols + c] = 1;
        }
      }
    }
  }
  Layer& mx = site->dem.Add(layers::kMax);
  Layer& mn = site->dem.Add(layers::kMin);
  Layer& me = site->dem.Add(layers::kMean);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const std::uint64_t key =
          (static_cast<std::uint64_t>(r) << 32) | static_cast<std::uint32_t>(c);
      const float z = surf.at(r, c) + static_cast<float>(0.06 * (Unit(key) - 0.5));
      if (r % 2 == 0) {
        mx.at(r, c) = z + 0.02f;
        mn.at(r, c) = z - 0.02f;
        me.at(r, c) = z;
      } else {
        mx.at(r, c) = mn.at(r, c) = me.at(r, c) = z;
      }
    }
  }
  return site;
}

const SynthSite& Site(int side) {
  static std::map<int, std::unique_ptr<SynthSite>> cache;
  auto& s = cache[side];
  if (!s) s = MakeSite(side, side);
  return *s;
}

// The per-day chain with its reusable buffers.
struct Chain {
  ground::GroundParams gp;
  segment::ClusterParams cp;
  segment::SubclusterParams sp;
  ground::GroundWorkspace gws;
  segment::ClusterWorkspace cws;
  segment::SubclusterWorkspace sws;
  Layer day_ground, fused, hag;
  std::vector<segment::Cluster> clusters;
  std::vector<segment::SubclusterTree> trees;

  void Ground(const ground::DemLayers& dem) {
    auto n = ground::ExtractDayGround(*dem.lowest, kCell, gp, gws, day_ground);
    if (!n.ok()) std::abort();
  }
  void Holes(const ground::DemLayers& dem) {
    fused = day_ground;  // single day: the fused ground is the day's, hole-filled
    const Layer* measured[] = {dem.top};
    if (!ground::FillGroundHoles(fused, kCell, gp, gws, measured).ok()) std::abort();
  }
  void Hag(const ground::DemLayers& dem) {
    if (!ground::ComputeHeightAboveGround(*dem.top, day_ground, fused, hag).ok()) std::abort();
  }
  void Clusters(const ground::DemLayers& dem) {
    auto c = segment::ExtractClusters(dem, hag, cp, cws);
    if (!c.ok()) std::abort();
    clusters = *std::move(c);
  }
  void Trees() {
    trees.resize(clusters.size());
    for (std::size_t i = 0; i < clusters.size(); ++i)
      trees[i] = segment::BuildSubclusterTree(clusters[i], sp, sws);
  }
  void Run(const ground::DemLayers& dem) {
    Ground(dem);
    Holes(dem);
    Hag(dem);
    Clusters(dem);
    Trees();
  }
  std::size_t BytesHeld() const {
    std::size_t b = gws.BytesHeld() + (day_ground.values().capacity() + fused.values().capacity() +
                                       hag.values().capacity()) *
                                          sizeof(float);
    b += (cws.runs.capacity() * sizeof(segment::ClusterWorkspace::Run)) +
         (cws.parent.capacity() + cws.cluster_of_root.capacity() + cws.row_start.capacity()) * 4;
    for (const auto& c : clusters)
      b += c.cells.capacity() * sizeof(CellIndex) +
           c.points.capacity() * sizeof(segment::ObjectPoint);
    for (const auto& t : trees)
      for (const auto& n : t.nodes) b += n.cells.capacity() * sizeof(CellIndex) + sizeof(n);
    return b;
  }
};

ground::DemLayers Dem(const SynthSite& s) { return *ground::ResolveDemLayers(s.dem); }

std::int64_t PeakRssBytes() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stoll(line.substr(6)) * 1024;
  }
  return 0;
}

void SetNsPerCell(benchmark::State& state, std::int64_t cells) {
  state.counters["ns_per_cell"] = benchmark::Counter(
      static_cast<double>(cells) * 1e-9,
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["cells"] = static_cast<double>(cells);
}

// Stage benchmarks: the chain up to the stage runs once outside the timing.
void BM_GroundRegionGrowing(benchmark::State& state) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  Chain ch;
  ch.Ground(dem);
  for (auto _ : state) {
    ch.Ground(dem);
    benchmark::DoNotOptimize(ch.day_ground.data());
  }
  SetNsPerCell(state, s.grid.num_cells());
}

void BM_HoleFilling(benchmark::State& state) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  Chain ch;
  ch.Ground(dem);
  ch.Holes(dem);
  for (auto _ : state) {
    ch.Holes(dem);  // includes the copy of the day ground (one pass)
    benchmark::DoNotOptimize(ch.fused.data());
  }
  SetNsPerCell(state, s.grid.num_cells());
}

void BM_HeightAboveGround(benchmark::State& state) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  Chain ch;
  ch.Ground(dem);
  ch.Holes(dem);
  ch.Hag(dem);
  for (auto _ : state) {
    ch.Hag(dem);
    benchmark::DoNotOptimize(ch.hag.data());
  }
  SetNsPerCell(state, s.grid.num_cells());
}

void BM_ConnectedComponents(benchmark::State& state) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  Chain ch;
  ch.Ground(dem);
  ch.Holes(dem);
  ch.Hag(dem);
  ch.Clusters(dem);
  for (auto _ : state) {
    ch.Clusters(dem);  // clusters with their cells and DEM points
    benchmark::DoNotOptimize(ch.clusters.data());
  }
  SetNsPerCell(state, s.grid.num_cells());
  state.counters["clusters"] = static_cast<double>(ch.clusters.size());
}

void BM_SubclusterTrees(benchmark::State& state) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  Chain ch;
  ch.Run(dem);
  std::int64_t points = 0, nodes = 0;
  for (const auto& c : ch.clusters) points += static_cast<std::int64_t>(c.points.size());
  for (auto _ : state) {
    ch.Trees();
    benchmark::DoNotOptimize(ch.trees.data());
  }
  std::int64_t node_cells = 0;
  int max_depth = 0;
  for (const auto& t : ch.trees) {
    nodes += static_cast<std::int64_t>(t.nodes.size());
    std::vector<int> depth(t.nodes.size(), 0);
    for (std::size_t i = 0; i < t.nodes.size(); ++i) {
      node_cells += static_cast<std::int64_t>(t.nodes[i].cells.size());
      if (t.nodes[i].parent >= 0) depth[i] = depth[t.nodes[i].parent] + 1;
      max_depth = std::max(max_depth, depth[i]);
    }
  }
  state.counters["node_cells_per_object_cell"] =
      static_cast<double>(node_cells) / static_cast<double>(std::max<std::int64_t>(1, [&] {
        std::int64_t n = 0;
        for (const auto& c : ch.clusters) n += static_cast<std::int64_t>(c.cells.size());
        return n;
      }()));
  state.counters["max_depth"] = max_depth;
  SetNsPerCell(state, s.grid.num_cells());
  state.counters["object_points"] = static_cast<double>(points);
  state.counters["tree_nodes"] = static_cast<double>(nodes);
}

void BM_Chain(benchmark::State& state) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  Chain ch;
  ch.Run(dem);  // warm: buffers sized
  for (auto _ : state) {
    ch.Run(dem);
    benchmark::DoNotOptimize(ch.trees.data());
  }
  SetNsPerCell(state, s.grid.num_cells());
  const double cells = static_cast<double>(s.grid.num_cells());
  // DEM (3 float layers) + chain buffers + outputs, and the process's peak RSS (run the
  // benchmark alone with --benchmark_filter for a clean peak; the cached sites of other
  // sizes and the truth layers count otherwise).
  const double dem_bytes = 3.0 * 4.0 * cells;
  state.counters["held_B_per_cell"] = (dem_bytes + static_cast<double>(ch.BytesHeld())) / cells;
  state.counters["peak_rss_B_per_cell"] = static_cast<double>(PeakRssBytes()) / cells;
  // Ground error vs truth (day ground where present, else the filled fused ground).
  std::vector<float> err;
  std::int64_t obj_cells_as_ground = 0;
  for (std::int64_t i = 0; i < s.grid.num_cells(); ++i) {
    const float d = ch.day_ground.data()[i];
    const float g = IsMissing(d) ? ch.fused.data()[i] : d;
    if (!IsMissing(g)) err.push_back(std::fabs(g - s.truth_ground.data()[i]));
    if (s.object[i] && !IsMissing(d)) ++obj_cells_as_ground;
  }
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  state.counters["ground_err_median_cm"] = 100.0 * err[err.size() / 2];
  std::nth_element(err.begin(), err.begin() + err.size() * 95 / 100, err.end());
  state.counters["ground_err_p95_cm"] = 100.0 * err[err.size() * 95 / 100];
  state.counters["object_cells_as_ground"] = static_cast<double>(obj_cells_as_ground);
}

// The production per-flight chain (what pipeline::SegmentFlight runs before features):
// EstimateFlightGround with the earlier flights' accepted grounds (range(1) of them; the
// server passes up to 10) (steps 1-5: region growing,
// piles read as ground, the ground history, hole filling, height above ground), then
// clusters and subcluster trees. BM_Chain above is the single-day chain without steps 2-3.
// Both: earlier flights 3 cm apart (a site excavated everywhere), so every block has a
// trend; range(1) of them. `kept`: the history is folded once before, and each iteration
// folds one more flight and limits it to the window (what the server does per upload).
void ChainWithHistory(benchmark::State& state, bool kept) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  const int window = static_cast<int>(state.range(1));
  Chain ch;
  ground::FlightGround first, out;
  if (!ground::EstimateFlightGround(*dem.lowest, *dem.top, {}, kCell, ch.gp, ch.gws, first).ok())
    std::abort();
  std::vector<Layer> grounds(static_cast<std::size_t>(window), first.day_ground);
  std::vector<const Layer*> earlier;
  ground::GroundHistory history;
  for (std::size_t k = 0; k < grounds.size(); ++k) {
    const float dz = 0.03f * static_cast<float>(grounds.size() - k);
    for (float& v : grounds[k].values()) v += dz;
    earlier.push_back(&grounds[k]);
    if (kept && !ground::FoldGroundHistory(grounds[k], kCell, ch.gp, ch.gws, history).ok())
      std::abort();
  }
  std::size_t next = 0;
  auto run = [&] {
    if (kept && !ground::FoldGroundHistory(grounds[next++ % grounds.size()], kCell, ch.gp,
                                           ch.gws, history)
                     .ok()) {
      std::abort();
    }
    const ground::EarlierGrounds from =
        kept ? ground::EarlierGrounds(history, window) : ground::EarlierGrounds(earlier);
    if (!ground::EstimateFlightGround(*dem.lowest, *dem.top, from, kCell, ch.gp, ch.gws, out)
             .ok()) {
      std::abort();
    }
    auto c = segment::ExtractClusters(dem, out.height_above_ground, ch.cp, ch.cws);
    if (!c.ok()) std::abort();
    ch.clusters = *std::move(c);
    ch.Trees();
  };
  run();  // warm: buffers sized
  for (auto _ : state) {
    run();
    benchmark::DoNotOptimize(ch.trees.data());
  }
  SetNsPerCell(state, s.grid.num_cells());
  state.counters["earlier_flight_cells"] = static_cast<double>(
      out.source_cells[static_cast<int>(ground::GroundSource::kEarlierFlight)]);
}
void BM_ChainWithHistory(benchmark::State& state) { ChainWithHistory(state, false); }
BENCHMARK(BM_ChainWithHistory)
    ->Args({2048, 2})
    ->Args({4096, 2})
    ->Args({4096, 10})
    ->Unit(benchmark::kMillisecond);

// The server's per-upload chain (PipelineProcessor): the site's ground history is kept
// folded between uploads, so an upload folds the one flight before it
// (ground::FoldGroundHistory) and estimates its ground from the history limited to the
// newest range(1) flights, instead of rebuilding the window (BM_ChainWithHistory). Each
// iteration = one fold + the chain; the result is the same, bit for bit (ground_test).
void BM_ChainWithKeptHistory(benchmark::State& state) { ChainWithHistory(state, true); }
BENCHMARK(BM_ChainWithKeptHistory)
    ->Args({4096, 2})
    ->Args({4096, 10})
    ->Unit(benchmark::kMillisecond);

// The pieces of the kept history: folding one flight's ground into it, and the window's
// copy an upload works on (LimitGroundHistory).
void HistoryPiece(benchmark::State& state, bool limit) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  Chain ch;
  ground::FlightGround first;
  if (!ground::EstimateFlightGround(*dem.lowest, *dem.top, {}, kCell, ch.gp, ch.gws, first).ok())
    std::abort();
  Layer a = first.day_ground, b = first.day_ground;
  for (float& v : b.values()) v -= 0.03f;
  ground::GroundHistory kept, window;
  if (!ground::FoldGroundHistory(a, kCell, ch.gp, ch.gws, kept).ok()) std::abort();
  int k = 0;
  for (auto _ : state) {
    if (limit) {
      ground::LimitGroundHistory(kept, 10, window);
      benchmark::DoNotOptimize(window.estimate.data());
    } else {
      if (!ground::FoldGroundHistory(++k % 2 ? b : a, kCell, ch.gp, ch.gws, kept).ok())
        std::abort();
      benchmark::DoNotOptimize(kept.estimate.data());
    }
  }
  SetNsPerCell(state, s.grid.num_cells());
}
void BM_FoldGroundHistory(benchmark::State& state) { HistoryPiece(state, false); }
void BM_LimitGroundHistory(benchmark::State& state) { HistoryPiece(state, true); }
BENCHMARK(BM_FoldGroundHistory)->Arg(4096)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LimitGroundHistory)->Arg(4096)->Unit(benchmark::kMillisecond);

// PCL's APMF vs ours on the same (smaller) DEM: time, and ground error at the cells each
// method calls ground, object cells taken as ground, ground cells missed.
void GroundQuality(benchmark::State& state, const SynthSite& s, const std::vector<std::uint8_t>& g,
                   const Layer& lowest) {
  std::vector<float> err;
  std::int64_t obj_as_ground = 0, truth_ground = 0, found_ground = 0;
  for (std::int64_t i = 0; i < s.grid.num_cells(); ++i) {
    if (!s.object[i]) {
      ++truth_ground;
      found_ground += g[i];
    }
    if (!g[i]) continue;
    err.push_back(std::fabs(lowest.data()[i] - s.truth_ground.data()[i]));
    if (s.object[i]) ++obj_as_ground;
  }
  std::sort(err.begin(), err.end());
  state.counters["ground_err_median_cm"] = err.empty() ? -1 : 100.0 * err[err.size() / 2];
  state.counters["ground_err_p95_cm"] = err.empty() ? -1 : 100.0 * err[err.size() * 95 / 100];
  state.counters["object_cells_as_ground"] = static_cast<double>(obj_as_ground);
  state.counters["ground_recall"] = static_cast<double>(found_ground) / truth_ground;
}

void BM_PclApmfGround(benchmark::State& state) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  std::vector<std::uint8_t> mask;
  for (auto _ : state) {
    mask = RunApmf(*dem.lowest, ApmfParams());
    benchmark::DoNotOptimize(mask.data());
  }
  SetNsPerCell(state, s.grid.num_cells());
  GroundQuality(state, s, mask, *dem.lowest);
}

void BM_OurGroundSameDem(benchmark::State& state) {
  const SynthSite& s = Site(static_cast<int>(state.range(0)));
  const auto dem = Dem(s);
  Chain ch;
  for (auto _ : state) {
    ch.Ground(dem);
    benchmark::DoNotOptimize(ch.day_ground.data());
  }
  SetNsPerCell(state, s.grid.num_cells());
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(s.grid.num_cells()));
  for (std::size_t i = 0; i < mask.size(); ++i) mask[i] = !IsMissing(ch.day_ground.data()[i]);
  GroundQuality(state, s, mask, *dem.lowest);
}

// 2048^2 = 4.2M cells, 4096^2 = 16.8M cells.
BENCHMARK(BM_GroundRegionGrowing)->Arg(2048)->Arg(4096)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HoleFilling)->Arg(2048)->Arg(4096)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HeightAboveGround)->Arg(2048)->Arg(4096)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ConnectedComponents)->Arg(2048)->Arg(4096)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SubclusterTrees)->Arg(2048)->Arg(4096)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Chain)->Arg(2048)->Arg(4096)->Unit(benchmark::kMillisecond);
// APMF is O(cells x window^2): 512^2 = 262k cells (and 1024^2 when asked for).
BENCHMARK(BM_PclApmfGround)->Arg(512)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_OurGroundSameDem)->Arg(512)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace digmap::bench

BENCHMARK_MAIN();
