// Relocalization on a simulated drive (sparse-map paper, Fig. 14): a start every 5th step.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "core/reloc/map_file.h"
#include "core/reloc/semantic_map.h"
#include "core/reloc/tracker.h"
#include "gtest/gtest.h"
#ifdef DIGMAP_RELOC_HAVE_SIM
#include "core/sim/site_simulator.h"
#endif

namespace digmap::reloc {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct LogStep {
  WorldPoint position;
  double yaw = 0.0;
  Odometry odometry;
  int left = -1, right = -1;  // landmark indices
  double left_distance = 0.0, right_distance = 0.0;
};
struct DriveLog {
  std::vector<Landmark> landmarks;
  std::vector<LogStep> steps;
};

// A 200 x 150 m site: area centres, an office, toilets and poles; a drive around the site
// and across it, a step every 2 m, landmarks seen up to 60 m.
DriveLog SyntheticLog() {
  DriveLog log;
  const double ox = 381000.0, oy = 3951000.0;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ux(5.0, 195.0), uy(5.0, 145.0);
  const std::vector<std::string> cats = {"sediment",
                                         "backhoe",
                                         "dump_truck",
                                         "construction_vehicle",
                                         "personal_vehicle",
                                         "construction_material",
                                         "site_office",
                                         "toilet",
                                         "toilet",
                                         "pole",
                                         "pole",
                                         "pole",
                                         "pole",
                                         "pole",
                                         "pole",
                                         "dump_truck",
                                         "construction_material"};
  for (const std::string& c : cats) {
    for (;;) {
      const WorldPoint p{ox + ux(rng), oy + uy(rng)};
      bool ok = true;
      for (const Landmark& l : log.landmarks) {
        if (std::hypot(l.position.x - p.x, l.position.y - p.y) < (l.category == c ? 30.0 : 8.0))
          ok = false;
      }
      if (ok) {
        log.landmarks.push_back({c, p});
        break;
      }
    }
  }
  const std::vector<WorldPoint> route = {{20, 20}, {180, 20}, {180, 130}, {20, 130},
                                         {20, 75}, {180, 75}, {180, 20}};
  std::vector<TraversalPose> poses;
  double carry = 0.0;
  for (std::size_t k = 0; k + 1 < route.size(); ++k) {
    const WorldPoint a = route[k], b = route[k + 1];
    const double len = std::hypot(b.x - a.x, b.y - a.y), yaw = std::atan2(b.y - a.y, b.x - a.x);
    double s = carry;
    for (; s <= len + 1e-9; s += 2.0) {
      poses.push_back({{ox + a.x + (b.x - a.x) * s / len, oy + a.y + (b.y - a.y) * s / len}, yaw});
    }
    carry = s - len;
  }
  NodeMap truth_map;  // landmarks unmerged: the true nearest per side
  for (const Landmark& l : log.landmarks)
    EXPECT_TRUE(truth_map.AddNode(l.category, l.position).ok());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    LogStep st;
    st.position = poses[i].position;
    st.yaw = poses[i].yaw;
    if (i > 0) {
      const TraversalPose& p = poses[i - 1];
      const double dx = st.position.x - p.position.x, dy = st.position.y - p.position.y;
      st.odometry = {dx * std::cos(p.yaw) + dy * std::sin(p.yaw),
                     -dx * std::sin(p.yaw) + dy * std::cos(p.yaw),
                     std::remainder(st.yaw - p.yaw, 2 * kPi)};
    }
    const SideNodes s = NearestSideNodes(truth_map, poses[i], 60.0);
    st.left = s.left;
    st.right = s.right;
    st.left_distance = s.left_distance;
    st.right_distance = s.right_distance;
    log.steps.push_back(st);
  }
  return log;
}

#ifdef DIGMAP_RELOC_HAVE_SIM
DriveLog SimulatorLog() {
  DriveLog log;
  auto sim = sim::SiteSimulator::Create(sim::SimConfig::Default());
  EXPECT_TRUE(sim.ok()) << sim.status();
  if (!sim.ok()) return log;
  for (const sim::Landmark& l : sim->site().landmarks)
    log.landmarks.push_back({l.category, l.position});
  for (const sim::DriveStep& d : sim->Drive()) {
    LogStep st;
    st.position = d.pose.position;
    st.yaw = d.pose.yaw;
    st.odometry = {d.odom_forward, d.odom_left, d.odom_yaw};
    st.left = d.left_landmark;
    st.right = d.right_landmark;
    st.left_distance = d.left_distance;
    st.right_distance = d.right_distance;
    log.steps.push_back(st);
  }
  return log;
}
#endif

struct RunStats {
  int starts = 0;
  int converged = 0;
  int converged_within_2m = 0;
  int always_within_3m = 0;  // starts whose truth had a candidate within 3 m at every step
  int truth_dropped = 0;     // starts with a step where no candidate was within kTruthTol
  double worst_nearest = 0;  // largest truth-to-nearest-candidate distance seen [m]
  double worst_m2 = 0;       // largest squared Mahalanobis distance of the truth to the nearest
  int steps_outside_gate = 0, steps_tracked = 0;
  std::vector<int> steps_to_converge;
  std::vector<double> error_at_convergence, final_error;
  int nodes = 0;
  int merged_inputs = 0;
};

// The truth counts as "among the candidates" when one lies within this [m]: twice the merge
// distance. Glancing circle pairs (the road crossing the line between two nodes) leave the
// paper's mean-merged positions a few metres off at 0.3 m range noise; such a candidate is
// still the truth's hypothesis and is pulled back at the next sharp crossing.
constexpr double kTruthTol = 6.0;

// Over several noise seeds: every seed runs every start.
RunStats RunFig14(const DriveLog& log, const TrackerParams& params,
                  const std::vector<std::uint64_t>& seeds, double sigma_m, double miss_rate,
                  int max_steps) {
  RunStats stats;
  auto build = BuildNodeMap({}, log.landmarks);
  EXPECT_TRUE(build.ok()) << build.status();
  stats.nodes = static_cast<int>(build->map.size());
  stats.merged_inputs = static_cast<int>(log.landmarks.size()) - stats.nodes;
  auto map = *RelocMap::Create(build->map);
  for (const std::uint64_t seed : seeds) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0.0, sigma_m);
    std::bernoulli_distribution miss(miss_rate);
    for (std::size_t s = 0; s < log.steps.size(); s += 5) {
      ++stats.starts;
      auto tracker = *RelocTracker::Create(map, params);
      bool initialized = false, converged = false, dropped = false, within3 = true;
      const std::size_t end = std::min(log.steps.size(), s + max_steps);
      for (std::size_t k = s; k < end; ++k) {
        const LogStep& st = log.steps[k];
        Observation o;
        if (st.left >= 0 && !miss(rng)) {
          o.left = SideObservation{log.landmarks[st.left].category,
                                   std::max(0.0, st.left_distance + noise(rng))};
        }
        if (st.right >= 0 && !miss(rng)) {
          o.right = SideObservation{log.landmarks[st.right].category,
                                    std::max(0.0, st.right_distance + noise(rng))};
        }
        std::optional<Odometry> odo;
        if (k > s) odo = st.odometry;
        auto r = tracker.Step(odo, o);
        EXPECT_TRUE(r.ok());
        if (!r.ok()) return stats;
        if (r->num_candidates > 0) initialized = true;
        if (!initialized) continue;  // waiting for a first two-sided observation
        double nearest = INFINITY, nearest_m2 = INFINITY;
        for (const Candidate& c : tracker.candidates()) {
          const double dx = st.position.x - c.position.x, dy = st.position.y - c.position.y;
          nearest = std::min(nearest, std::hypot(dx, dy));
          const auto& pc = c.position_cov;
          const double det = pc[0] * pc[2] - pc[1] * pc[1];
          if (det > 0) {
            nearest_m2 = std::min(nearest_m2,
                                  (pc[2] * dx * dx - 2 * pc[1] * dx * dy + pc[0] * dy * dy) / det);
          }
        }
        stats.worst_m2 = std::max(stats.worst_m2, nearest_m2);
        if (nearest_m2 > 16.0) ++stats.steps_outside_gate;
        ++stats.steps_tracked;
        stats.worst_nearest = std::max(stats.worst_nearest, nearest);
        if (nearest > 3.0) within3 = false;
        if (nearest > kTruthTol && !dropped) {
          dropped = true;
          std::printf(
              "  seed %llu start %zu: no candidate within %.0f m of the truth at step %zu "
              "(nearest %.2f m, %d candidates)\n",
              static_cast<unsigned long long>(seed), s, kTruthTol, k, nearest, r->num_candidates);
        }
        if (!converged && r->converged) {
          converged = true;
          const double err =
              std::hypot(r->best->position.x - st.position.x, r->best->position.y - st.position.y);
          ++stats.converged;
          if (err <= 2.0) ++stats.converged_within_2m;
          stats.steps_to_converge.push_back(static_cast<int>(k - s) + 1);
          stats.error_at_convergence.push_back(err);
        }
        if (k + 1 == end && r->best) {
          stats.final_error.push_back(
              std::hypot(r->best->position.x - st.position.x, r->best->position.y - st.position.y));
        }
      }
      if (dropped) ++stats.truth_dropped;
      if (within3) ++stats.always_within_3m;
    }
  }
  return stats;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double Max(const std::vector<double>& v) {
  return v.empty() ? NAN : *std::max_element(v.begin(), v.end());
}

void Report(const char* name, const DriveLog& log, const RunStats& s) {
  std::vector<double> steps(s.steps_to_converge.begin(), s.steps_to_converge.end());
  std::printf(
      "%s: %zu landmarks -> %d nodes (%d merged), %zu steps; %d starts: converged %d (%.0f%%), "
      "within 2 m %d (%.0f%%); steps to converge median %.0f max %.0f; error at convergence "
      "median %.2f m max %.2f m; final error median %.2f m max %.2f m; truth within 3 m at "
      "every step in %d starts, dropped (> %.0f m) in %d; worst truth-to-nearest %.2f m; "
      "worst m2 %.1f, steps outside gate %d of %d\n",
      name, log.landmarks.size(), s.nodes, s.merged_inputs, log.steps.size(), s.starts, s.converged,
      100.0 * s.converged / s.starts, s.converged_within_2m,
      100.0 * s.converged_within_2m / s.starts, Median(steps), Max(steps),
      Median(s.error_at_convergence), Max(s.error_at_convergence), Median(s.final_error),
      Max(s.final_error), s.always_within_3m, kTruthTol, s.truth_dropped, s.worst_nearest,
      s.worst_m2, s.steps_outside_gate, s.steps_tracked);
}

// Eight noise realizations of every start.
const std::vector<std::uint64_t> kSeeds = {42, 1, 2, 3, 4, 5, 6, 7};

TrackerParams PaperParams() { return TrackerParams{}; }
TrackerParams TrackingParams() {
  TrackerParams p;
  p.filter.candidates.spawn_every_step = false;
  return p;
}

// The paper's mean-merge update (with its gates and heading fit), candidates spawned when
// none remain: the update the filter replaced, measured in the same run for comparison.
TrackerParams MeanMergeTrackingParams() {
  TrackerParams p;
  p.update = RepeatUpdate::kMeanMerge;
  p.mean_merge.candidates.spawn_every_step = false;
  return p;
}

// Sigma 0.3 m range noise, 5% of the side observations missed, 80 steps at most per start,
// 8 noise seeds. Three trackers run; the numbers are printed. "Dropped": a step at which no
// candidate lies within kTruthTol of the truth (all of them gone counts too).
TEST(RelocSimTest, SyntheticSiteFig14) {
  const DriveLog log = SyntheticLog();
  const RunStats paper = RunFig14(log, PaperParams(), kSeeds, 0.3, 0.05, 80);
  Report("synthetic, filter, spawn every step (paper rule)", log, paper);
  const RunStats s = RunFig14(log, TrackingParams(), kSeeds, 0.3, 0.05, 80);
  Report("synthetic, filter, spawn when empty (digmapd)", log, s);
  const RunStats mm = RunFig14(log, MeanMergeTrackingParams(), kSeeds, 0.3, 0.05, 80);
  Report("synthetic, mean-merge, spawn when empty", log, mm);
  EXPECT_EQ(s.truth_dropped, 0);                              // measured 0 / 568
  EXPECT_GT(s.converged_within_2m, 0.9 * s.starts);           // measured 551 / 568
  EXPECT_LE(paper.truth_dropped, 3);                          // measured 0 / 568
  EXPECT_GT(paper.converged_within_2m, 0.65 * paper.starts);  // measured 400 / 568
  EXPECT_LT(s.truth_dropped, mm.truth_dropped);
}

#ifdef DIGMAP_RELOC_HAVE_SIM
TEST(RelocSimTest, SimulatorDriveFig14) {
  const DriveLog log = SimulatorLog();
  ASSERT_FALSE(log.steps.empty());
  {
    auto build = BuildNodeMap({}, log.landmarks);
    ASSERT_TRUE(build.ok());
    const std::string text = ExportMapText(build->map), bin = EncodeMapBinary(build->map);
    std::printf(
        "simulator node map: %zu nodes, text file %zu bytes (%.1f per node), binary %zu "
        "bytes (%.1f per node)\n",
        build->map.size(), text.size(), double(text.size()) / build->map.size(), bin.size(),
        double(bin.size()) / build->map.size());
    auto back = ImportMapText(text);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(*back, build->map);
  }
  const RunStats paper = RunFig14(log, PaperParams(), kSeeds, 0.3, 0.05, 80);
  Report("simulator, filter, spawn every step (paper rule)", log, paper);
  const RunStats s = RunFig14(log, TrackingParams(), kSeeds, 0.3, 0.05, 80);
  Report("simulator, filter, spawn when empty (digmapd)", log, s);
  const RunStats mm = RunFig14(log, MeanMergeTrackingParams(), kSeeds, 0.3, 0.05, 80);
  Report("simulator, mean-merge, spawn when empty", log, mm);
  // Along the pole-lined road the vehicle crosses the line through its two nodes; without
  // the mirror fork 4 of 160 starts followed the mirror branch 6.3-6.7 m sideways
  // (docs/relocalization.md).
  EXPECT_EQ(s.truth_dropped, 0);                      // measured 0 / 160
  EXPECT_GT(s.converged_within_2m, 0.85 * s.starts);  // measured 150 / 160
  EXPECT_LE(paper.truth_dropped, 2);                 // measured 0 / 160
  EXPECT_LT(s.truth_dropped, mm.truth_dropped);
}
#endif

}  // namespace
}  // namespace digmap::reloc
