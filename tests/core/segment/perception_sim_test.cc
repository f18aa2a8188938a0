// Ground and object extraction on the simulated site, measured against its ground truth.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include "core/ground/ground.h"
#include "core/segment/clusters.h"
#include "core/sim/site_simulator.h"
#include "gtest/gtest.h"

namespace digmap::segment {
namespace {

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const std::size_t k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

TEST(PerceptionSimTest, GroundErrorAndObjectRecallOnTinySite) {
  // Four days: with only two, the per-cell median is the mean and a sub-30-degree pile that
  // sits in the sediment area on both days stays ground (the paper's stated limitation of
  // III-A); two days give ~89% recall, three or more ~97%.
  sim::SimConfig config = sim::SimConfig::Tiny();
  config.num_days = 4;
  auto sim = sim::SiteSimulator::Create(config);
  ASSERT_TRUE(sim.ok()) << sim.status();
  const int num_days = sim->config().num_days;
  std::vector<sim::DayFlight> days;
  for (int d = 0; d < num_days; ++d) {
    auto day = sim->Day(d);
    ASSERT_TRUE(day.ok()) << day.status();
    days.push_back(*std::move(day));
  }
  std::vector<const LayeredRaster*> dems;
  for (const auto& d : days) dems.push_back(&d.dem);
  auto ground = ground::EstimateGround(dems, ground::GroundParams());
  ASSERT_TRUE(ground.ok()) << ground.status();

  // Variant 0: the paper's clustering; variant 1: with bridge_single_value_rows.
  int objects = 0, found = 0, found_bridged = 0;
  ClusterParams bridged_params;
  bridged_params.bridge_single_value_rows = true;
  std::vector<double> err_all, err_open;
  for (int d = 0; d < num_days; ++d) {
    const sim::DayTruth& truth = days[d].truth;
    // Ground used for height above ground.
    for (int r = 0; r < truth.ground.rows(); ++r) {
      for (int c = 0; c < truth.ground.cols(); ++c) {
        const float t = truth.ground.at(r, c);
        const float g = (*ground)[d].ground.at(r, c);
        if (std::isnan(t) || std::isnan(g)) continue;
        const double e = std::fabs(static_cast<double>(g) - t);
        err_all.push_back(e);
        if (std::isnan(truth.labels.at(r, c))) err_open.push_back(e);
      }
    }
    std::map<std::pair<int, int>, int> cluster_of, bridged_of;
    for (int variant = 0; variant < 2; ++variant) {
      auto clusters = ExtractClusters(days[d].dem, (*ground)[d].height_above_ground,
                                      variant == 0 ? ClusterParams() : bridged_params);
      ASSERT_TRUE(clusters.ok()) << clusters.status();
      auto& of = variant == 0 ? cluster_of : bridged_of;
      for (std::size_t k = 0; k < clusters->size(); ++k)
        for (const CellIndex& c : (*clusters)[k].cells) of[{c.row, c.col}] = static_cast<int>(k);
    }
    // Whether one cluster covers more than half of `cells`.
    auto covered = [](const std::map<std::pair<int, int>, int>& of,
                      const std::vector<CellIndex>& cells, int* best_out) {
      std::map<int, int> votes;
      for (const CellIndex& c : cells) {
        auto it = of.find({c.row, c.col});
        if (it != of.end()) ++votes[it->second];
      }
      int best = 0;
      for (const auto& [k, n] : votes) best = std::max(best, n);
      *best_out = best;
      return 2 * best > static_cast<int>(cells.size());
    };
    // An object's footprint here is its visible part: cells whose DEM top is more than
    // 0.5 m above the true ground (a cone's low skirt is below the paper's threshold by
    // design, and on the alternate rows thin objects show only their mean height).
    const Layer& top = days[d].dem.Has(layers::kMax) ? days[d].dem.at(layers::kMax)
                                                     : days[d].dem.at(layers::kElevation);
    for (const sim::TruthObject& obj : truth.objects) {
      if (obj.height < 0.5f || obj.cells.empty()) continue;
      std::vector<CellIndex> visible;
      for (const CellIndex& c : obj.cells)
        if (top.at(c) - truth.ground.at(c) > 0.5f) visible.push_back(c);
      if (visible.empty()) continue;
      ++objects;
      int best = 0, best_bridged = 0;
      if (covered(bridged_of, visible, &best_bridged)) ++found_bridged;
      if (covered(cluster_of, visible, &best)) {
        ++found;
      } else {
        std::printf("  missed day %d object %lld %s h=%.2f cells=%zu best=%d\n", d,
                    static_cast<long long>(obj.id), obj.kind.c_str(), obj.height, visible.size(),
                    best);
      }
    }
  }
  const double median = Percentile(err_all, 0.5), p95 = Percentile(err_all, 0.95);
  const double median_open = Percentile(err_open, 0.5), p95_open = Percentile(err_open, 0.95);
  const double recall = objects > 0 ? static_cast<double>(found) / objects : 0.0;
  const double recall_bridged = objects > 0 ? static_cast<double>(found_bridged) / objects : 0.0;
  std::printf(
      "ground error all cells: median %.1f cm, p95 %.1f cm; off objects: median %.1f cm, p95 "
      "%.1f cm; object recall %d / %d = %.3f (bridging single-value rows: %d = %.3f)\n",
      100 * median, 100 * p95, 100 * median_open, 100 * p95_open, found, objects, recall,
      found_bridged, recall_bridged);
  RecordProperty("ground_median_cm", static_cast<int>(std::lround(1000 * median)) / 10.0);
  EXPECT_LT(median, 0.05);
  EXPECT_LT(p95, 0.30);
  ASSERT_GT(objects, 5);
  // Aim 0.95 (measured 0.955 on this config). The remaining misses are understood: a fence
  // along the west border, cut into pieces by the ragged no-return band there; a pile below
  // 30 degrees taken as ground; a one-cell spike. 0.93
  // leaves room for simulator retuning without hiding a real regression (one fewer object
  // found costs 0.9 points).
  EXPECT_GE(recall, 0.93);
  EXPECT_GE(recall_bridged, recall);
}

}  // namespace
}  // namespace digmap::segment
