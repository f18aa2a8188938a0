// The semantic map on the simulated site: region IoU against the true usual areas, parking
// inside the true dump-truck area on free ground, semantic vs obstacle-only paths.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>

#include <gtest/gtest.h>

#include "core/fuse/fused_map.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/region.h"
#include "core/plan/costmap.h"
#include "core/plan/parking.h"
#include "core/plan/snap.h"
#include "core/plan/path_planner.h"
#include "absl/strings/str_format.h"
#include "core/sim/site_simulator.h"

namespace digmap::plan {
namespace {

constexpr ObjectClass kAreaClasses[] = {
    ObjectClass::kSediment,         ObjectClass::kBackhoe,           ObjectClass::kDumpTruck,
    ObjectClass::kConstructionVehicle, ObjectClass::kPersonalVehicle,
    ObjectClass::kConstructionMaterial};

constexpr int kSimDays = 20;

std::vector<Detection> ToDetections(const sim::DayTruth& truth) {
  std::vector<Detection> out;
  for (const sim::TruthObject& o : truth.objects) {
    Detection d;
    d.id = o.id;
    d.object_class = o.object_class;
    d.confidence = 1.0f;
    d.footprint.cells = o.cells;
    d.box = o.box;
    d.max_height = o.height;
    out.push_back(std::move(d));
  }
  return out;
}

// Everything the tests need, simulated once per binary.
struct SimWorld {
  std::unique_ptr<sim::SiteSimulator> sim;
  std::vector<sim::DayFlight> days;
  SiteGrid grid;
};

const SimWorld& World() {
  static const SimWorld* w = [] {
    auto* out = new SimWorld;
    // The Default site (200 x 150 m) flown on 20 days: enough days for the usual areas to
    // fill in (6 days leave large parts of the bigger areas unvisited).
    sim::SimConfig cfg = sim::SimConfig::Default();
    cfg.num_days = kSimDays;
    if (const char* e = std::getenv("DIGMAP_SIM_DAYS")) cfg.num_days = std::atoi(e);
    auto s = sim::SiteSimulator::Create(cfg);
    EXPECT_TRUE(s.ok()) << s.status();
    out->sim = std::make_unique<sim::SiteSimulator>(std::move(*s));
    out->grid = out->sim->site().grid;
    for (int k = 0; k < out->sim->config().num_days; ++k) {
      auto d = out->sim->Day(k);
      EXPECT_TRUE(d.ok()) << d.status();
      out->days.push_back(std::move(*d));
    }
    return out;
  }();
  return *w;
}

// Cells of the true areas of `c` valid on any day in [first, last].
std::vector<std::uint8_t> TruthMask(const SimWorld& w, ObjectClass c, int first, int last) {
  std::vector<std::uint8_t> m(static_cast<std::size_t>(w.grid.num_cells()), 0);
  for (const sim::UsualArea& a : w.sim->site().areas) {
    if (a.object_class != c || a.last_day < first || a.first_day > last) continue;
    ForEachCellInPolygon(w.grid, a.polygon, [&](CellIndex cell) { m[w.grid.LinearIndex(cell)] = 1; });
  }
  return m;
}

double RegionIoU(const SimWorld& w, const std::vector<fuse::SemanticRegion>& regions,
                 const std::vector<std::uint8_t>& truth) {
  std::vector<std::uint8_t> pred(truth.size(), 0);
  for (const auto& r : regions)
    for (const CellIndex& c : r.cells) pred[w.grid.LinearIndex(c)] = 1;
  std::int64_t i = 0, u = 0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    i += pred[k] && truth[k];
    u += pred[k] || truth[k];
  }
  return u ? static_cast<double>(i) / u : 0.0;
}

absl::StatusOr<fuse::FusedMap> FuseDays(const SimWorld& w, int first, int last,
                                        const fuse::FusionParams& p = {}) {
  auto fm = fuse::FusedMap::Create(w.grid, p);
  if (!fm.ok()) return fm.status();
  for (int k = first; k <= last; ++k) {
    absl::Status st = fm->AddDay(fuse::DayId{k}, k, ToDetections(w.days[k].truth));
    if (!st.ok()) return st;
  }
  return fm;
}

// The threshold table of docs/semantic-map.md, printed, and the default threshold's IoU per
// class asserted with all days fused.
TEST(SimSemanticTest, RegionIoUAgainstTrueAreas) {
  const SimWorld& w = World();
  const int n_all = static_cast<int>(w.days.size());
  auto fm = fuse::FusedMap::Create(w.grid);
  ASSERT_TRUE(fm.ok());
  const float thresholds[] = {0.1f, 0.2f, 0.3f, 0.5f};
  std::printf("mean region IoU over the 6 area classes | days x threshold\ndays ");
  for (float t : thresholds) std::printf("  %.2f", t);
  std::printf("\n");
  for (int n = 1; n <= n_all; ++n) {
    ASSERT_TRUE(fm->AddDay(fuse::DayId{n - 1}, n - 1, ToDetections(w.days[n - 1].truth)).ok());
    if (n != 1 && n != 6 && n != 10 && n != n_all) continue;
    std::printf("%4d ", n);
    for (float t : thresholds) {
      fuse::RegionParams rp;
      rp.threshold = t;
      double sum = 0.0;
      for (ObjectClass c : kAreaClasses) {
        auto regs = fuse::ExtractRegions(*fm, c, rp);
        ASSERT_TRUE(regs.ok());
        sum += RegionIoU(w, *regs, TruthMask(w, c, 0, n - 1));
      }
      std::printf("  %.3f", sum / 6);
    }
    std::printf("\n");
  }
  std::printf("per class at the default threshold %.2f, %d days:", fuse::kDefaultRegionThreshold, n_all);
  double mean_iou = 0.0;
  for (ObjectClass c : kAreaClasses) {
    auto regs = fuse::ExtractRegions(*fm, c);
    ASSERT_TRUE(regs.ok());
    const double iou = RegionIoU(w, *regs, TruthMask(w, c, 0, n_all - 1));
    std::printf(" %s %.3f", std::string(ObjectClassName(c)).c_str(), iou);
    EXPECT_GT(iou, 0.6) << ObjectClassName(c);
    mean_iou += iou / 6;
    for (const auto& r : *regs) EXPECT_LE(r.days_observed, n_all);
  }
  std::printf("; mean %.3f\n", mean_iou);
  EXPECT_GT(mean_iou, 0.7);
}

// Fig. 9: the material yard moves after change_day; a window of recent days shows the new
// yard, the full mean still shows both.
TEST(SimSemanticTest, WindowShowsTheLayoutChange) {
  const SimWorld& w = World();
  const int n = static_cast<int>(w.days.size());
  const int change = w.sim->site().change_day;
  ASSERT_GE(change, 0);
  ASSERT_LT(change + 6, n);
  fuse::FusionParams p;
  p.window_days = 6;
  auto fm = FuseDays(w, 0, n - 1, p);
  ASSERT_TRUE(fm.ok());
  auto regs = fuse::ExtractRegions(*fm, ObjectClass::kConstructionMaterial);
  ASSERT_TRUE(regs.ok());
  const double iou_new = RegionIoU(w, *regs, TruthMask(w, ObjectClass::kConstructionMaterial, n - 6, n - 1));
  const double iou_old = RegionIoU(w, *regs, TruthMask(w, ObjectClass::kConstructionMaterial, 0, 0));
  std::printf("material window IoU: new yard %.3f, old yard %.3f\n", iou_new, iou_old);
  EXPECT_GT(iou_new, 0.6);
  EXPECT_LT(iou_old, 0.1);
}

CostmapParams SimCostmapParams(ObjectClass destination) {
  CostmapParams cp;
  cp.inflation_radius_m = 1.25;  // dump truck half-width
  cp.max_slope_deg = 15.0;
  // The truck's own area and its destination's are not to be avoided.
  cp.class_weights[ToIndex(ObjectClass::kDumpTruck)] = 0.0f;
  cp.class_weights[ToIndex(destination)] = 0.0f;
  return cp;
}

// Parking on every day: inside the true dump-truck area, on free, flat ground; then the
// loading trip to the sediment yard avoids the frequently occupied areas.
TEST(SimSemanticTest, ParkingAndPathsOnEveryDay) {
  const SimWorld& w = World();
  const int n = static_cast<int>(w.days.size());
  auto fm = FuseDays(w, 0, n - 1);
  ASSERT_TRUE(fm.ok());
  auto sm = fuse::BuildSemanticMap(*fm);
  ASSERT_TRUE(sm.ok());
  const auto& site = w.sim->site();
  const sim::UsualArea* dump_area = nullptr;
  for (const auto& a : site.areas)
    if (a.object_class == ObjectClass::kDumpTruck) dump_area = &a;
  ASSERT_NE(dump_area, nullptr);
  const auto sediment = sm->RegionsOf(ObjectClass::kSediment);
  ASSERT_FALSE(sediment.empty());
  PlannerWorkspace ws;
  double worst_ratio = 0.0, worst_len = 0.0, sum_plain = 0.0, sum_sem = 0.0;
  int meaningful = 0;
  for (int k = 0; k < n; ++k) {
    const sim::DayTruth& truth = w.days[k].truth;
    const Layer slope = SlopeDegrees(truth.ground, w.grid.cell_size);
    auto cm = Costmap::Build(w.grid, {&truth.labels, 0.0f, &slope}, &*sm,
                             SimCostmapParams(ObjectClass::kSediment));
    ASSERT_TRUE(cm.ok()) << cm.status();
    ParkingRequest q;
    q.vehicle = {ObjectClass::kDumpTruck, 8.0, 2.5, 0.5};
    q.start = site.entrance.position;
    auto res = SuggestParking(*cm, *sm, q);
    ASSERT_TRUE(res.ok()) << res.status();
    ASSERT_EQ(res->outcome, ParkingOutcome::kOk) << "day " << k << ": " << res->explanation;
    for (const ParkingPose& p : res->poses) {
      for (const WorldPoint& corner : p.footprint.Corners())
        EXPECT_TRUE(PolygonContains(dump_area->polygon, corner))
            << "day " << k << " corner " << corner.x - w.grid.origin_x << ","
            << corner.y - w.grid.origin_y << " pose " << p.position.x - w.grid.origin_x << ","
            << p.position.y - w.grid.origin_y << " yaw " << p.yaw << " pot " << p.mean_potential;
      ForEachCellInBox(w.grid, p.footprint, [&](CellIndex c) {
        EXPECT_TRUE(IsMissing(truth.labels.at(c))) << "day " << k << " footprint on an object";
        EXPECT_FALSE(slope.at(c) > 15.0f) << "day " << k;
      });
    }
    // Fig. 10: entrance -> suggested pose.
    PathRequest to_pose;
    to_pose.start = site.entrance.position;
    to_pose.goal = res->poses[0].position;
    to_pose.smooth = false;
    auto r1 = PlanPath(*cm, to_pose, ws);
    ASSERT_TRUE(r1.ok()) << "day " << k << ": " << r1.status();
    EXPECT_LE(r1->semantic.occupied_share, r1->obstacle_only->occupied_share + 1e-9);
    EXPECT_LE(r1->semantic.length_m, 1.15 * r1->obstacle_only->length_m);
    // Loading trip: suggested pose -> the sediment yard (free cell nearest its centroid).
    const CellIndex cc = w.grid.CellAtUnchecked(sediment[0]->centroid);
    const std::int32_t comp = cm->Component(*w.grid.CellAt(to_pose.goal));
    CellIndex goal = cc;
    double best = 1e18;
    for (const CellIndex& c : sediment[0]->cells) {
      if (cm->Component(c) != comp) continue;
      const double d = std::hypot(c.row - cc.row, c.col - cc.col);
      if (d < best) {
        best = d;
        goal = c;
      }
    }
    ASSERT_LT(best, 1e18);
    PathRequest trip;
    trip.start = to_pose.goal;
    trip.goal = w.grid.CellCenter(goal);
    auto r2 = PlanPath(*cm, trip, ws);
    ASSERT_TRUE(r2.ok()) << "day " << k << ": " << r2.status();
    const PlannedPath& sem = r2->semantic;
    const PlannedPath& plain = *r2->obstacle_only;
    if (plain.occupied_share >= 0.02) {  // the obstacle-only path does cross occupied areas
      ++meaningful;
      EXPECT_LE(sem.occupied_share, 0.5 * plain.occupied_share) << "day " << k;
      EXPECT_LE(sem.smoothed_occupied_share, 0.5 * plain.smoothed_occupied_share) << "day " << k;
    } else {
      EXPECT_LE(sem.occupied_share, plain.occupied_share + 1e-9) << "day " << k;
    }
    EXPECT_LE(sem.length_m, 1.15 * plain.length_m) << "day " << k;
    EXPECT_LE(sem.smoothed_length_m, 1.15 * plain.smoothed_length_m) << "day " << k;
    for (std::size_t i = 1; i < sem.waypoints.size(); ++i)
      ASSERT_TRUE(SegmentFree(*cm, sem.waypoints[i - 1], sem.waypoints[i], 0.0)) << "day " << k;
    worst_ratio = std::max(worst_ratio, plain.occupied_share > 0 ? sem.occupied_share / plain.occupied_share : 0.0);
    worst_len = std::max(worst_len, sem.length_m / plain.length_m);
    sum_plain += plain.occupied_share;
    sum_sem += sem.occupied_share;
  }
  EXPECT_GE(meaningful, n / 2);
  std::printf("loading trip over %d days (%d cross occupied areas obstacle-only): occupied share "
              "semantic %.3f vs obstacle-only %.3f (mean); worst share ratio %.3f, worst length "
              "ratio %.3f\n",
              n, meaningful, sum_sem / n, sum_plain / n, worst_ratio, worst_len);
}


// The dump-truck controller asks for a goal every day: on sites of the randomized families
// (layout 2: queues on haul roads, angled parking, narrow truck areas), each day's map fused
// from the days so far. On every day with any dump-truck history a goal comes back, and at
// the best goal stands where dump trucks stood on the days so far (a goal outside the area
// says so).
TEST(SimSemanticTest, ADumpTruckGoalOnEveryDayWithHistory) {
  int days_with_history = 0, days_with_goal = 0, goals = 0, goals_inside = 0, outside_marked = 0;
  int best_goals = 0, best_in_area = 0, best_where_used = 0, boxed_in = 0, goals_where_used = 0;
  for (int family = 1; family <= 3; ++family) {
    sim::SimConfig cfg;
    cfg.seed = 4100 + static_cast<std::uint64_t>(family);
    cfg.width_m = 160.0;
    cfg.height_m = 120.0;
    cfg.num_days = 8;
    cfg.object_family = family;
    cfg.terrain_family = family;
    cfg.sensor_family = family;
    cfg.layout = 2;
    auto sim = sim::SiteSimulator::Create(cfg);
    ASSERT_TRUE(sim.ok()) << sim.status();
    const SiteGrid grid = sim->site().grid;
    auto fm = fuse::FusedMap::Create(grid, {});
    ASSERT_TRUE(fm.ok());
    bool seen = false;
    // Where dump trucks stood on the days so far, grown by 2.5 m (the fused field's halo).
    std::vector<std::uint8_t> used(static_cast<std::size_t>(grid.num_cells()), 0);
    const int halo = static_cast<int>(std::lround(2.5 / grid.cell_size));
    for (int k = 0; k < cfg.num_days; ++k) {
      auto day = sim->Day(k);
      ASSERT_TRUE(day.ok()) << day.status();
      ASSERT_TRUE(fm->AddDay(fuse::DayId{k}, k, ToDetections(day->truth)).ok());
      for (const auto& o : day->truth.objects) {
        if (o.object_class != ObjectClass::kDumpTruck) continue;
        seen = true;
        for (const CellIndex& c : o.cells) {
          for (int dr = -halo; dr <= halo; ++dr)
            for (int dc = -halo; dc <= halo; ++dc) {
              const CellIndex n{c.row + dr, c.col + dc};
              if (grid.Contains(n)) used[grid.LinearIndex(n)] = 1;
            }
        }
      }
      if (!seen) continue;
      ++days_with_history;
      auto sm = fuse::BuildSemanticMap(*fm);
      ASSERT_TRUE(sm.ok());
      const Layer slope = SlopeDegrees(day->truth.ground, grid.cell_size);
      auto cm = Costmap::Build(grid, {&day->truth.labels, 0.0f, &slope}, &*sm,
                               SimCostmapParams(ObjectClass::kSediment));
      ASSERT_TRUE(cm.ok()) << cm.status();
      ParkingRequest q;
      q.vehicle = {ObjectClass::kDumpTruck, 8.0, 2.5, 0.5};
      // As the server does for a start defaulted to the entrance (on the site's edge).
      q.start = SnapToFree(*cm, sim->site().entrance.position, 10.0);
      auto res = SuggestParking(*cm, *sm, q);
      ASSERT_TRUE(res.ok()) << res.status();
      // A start boxed in by objects (trucks queued at the gate, family 2) reaches no pose
      // from where it is: the goal comes from the nearest open ground, and says so.
      EXPECT_EQ(res->outcome, ParkingOutcome::kOk)
          << "family " << family << " day " << k << ": " << res->explanation;
      if (res->outcome != ParkingOutcome::kOk) continue;
      if (res->boxed_in_start) {
        ++boxed_in;
        std::printf("family %d day %d: %s\n", family, k, res->explanation.c_str());
        EXPECT_NE(res->explanation.find("boxed in"), std::string::npos);
        for (const ParkingPose& p : res->poses) {
          EXPECT_NE(p.reasons.find("boxed in"), std::string::npos);
          EXPECT_EQ(cm->Component(*grid.CellAt(p.position)),
                    cm->Component(*grid.CellAt(*res->boxed_in_start)));
        }
      }
      ++days_with_goal;
      for (const ParkingPose& p : res->poses) {
        ++goals;
        bool inside = false;
        for (const sim::UsualArea& a : sim->site().areas) {
          if (a.object_class == ObjectClass::kDumpTruck && a.first_day <= k && k <= a.last_day &&
              PolygonContains(a.polygon, p.position)) {
            inside = true;
          }
        }
        goals_inside += inside;
        if (const auto pc = grid.CellAt(p.position)) goals_where_used += used[grid.LinearIndex(*pc)];
        if (&p == &res->poses.front()) {
          ++best_goals;
          best_in_area += inside;
          const auto pc = grid.CellAt(p.position);
          best_where_used += pc && used[grid.LinearIndex(*pc)];
        }
        outside_marked += p.placement == ParkingPose::Placement::kOutsideArea;
        ForEachCellInBox(grid, p.footprint, [&](CellIndex c) {
          EXPECT_TRUE(IsMissing(day->truth.labels.at(c))) << "day " << k << " footprint on an object";
        });
      }
    }
  }
  std::printf("days with dump-truck history %d (start boxed in on %d), with a goal %d; best "
              "goals inside the declared area %d of %d, where trucks stood %d; all goals %d, "
              "inside the declared area %d (%.1f%%), where trucks stood %d (%.1f%%), marked "
              "outside %d\n",
              days_with_history, boxed_in, days_with_goal, best_in_area, best_goals,
              best_where_used, goals, goals_inside, goals ? 100.0 * goals_inside / goals : 0.0,
              goals_where_used, goals ? 100.0 * goals_where_used / goals : 0.0, outside_marked);
  EXPECT_GT(days_with_history, 12);
  EXPECT_EQ(days_with_goal, days_with_history) << "a goal on every day with truck history";
  // The best goal lies where trucks actually stood. The layout's declared truck area is not
  // that place on these families (trucks queue on haul roads): printed, not asserted;
  // ParkingAndPathsOnEveryDay asserts every pose inside the declared area on the classic
  // layout, where trucks use it.
  EXPECT_GE(best_where_used, 0.85 * best_goals);
}

}  // namespace
}  // namespace digmap::plan
