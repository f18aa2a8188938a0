// Costmap: inflation, clearance, slope, soft cost, components; smoothing; path reports.
#include "core/plan/costmap.h"

#include <gtest/gtest.h>

#include "core/plan/path_planner.h"
#include "core/plan/plan_failure.h"
#include "core/plan/smoothing.h"
#include "test_maps.h"

namespace digmap::plan {
namespace {

using testing::FillRect;
using testing::Grid;
using testing::MakeSemantic;

TEST(CostmapTest, InflationClearanceAndCost) {
  const SiteGrid g = Grid(40, 40);
  Layer hag(40, 40, 0.0f);
  hag.at(20, 20) = 2.0f;  // an object cell (height above ground 2 m)
  hag.at(5, 5) = 0.4f;    // below the 0.5 m threshold: not an object
  CostmapParams p;
  p.inflation_radius_m = 1.0;  // 4 cells
  auto cm = Costmap::Build(g, {&hag, 0.5f, nullptr}, nullptr, p);
  ASSERT_TRUE(cm.ok()) << cm.status();
  EXPECT_TRUE(cm->IsObstacle({20, 20}));
  EXPECT_FALSE(cm->IsObstacle({5, 5}));
  EXPECT_TRUE(cm->IsLethal({20, 24}));   // exactly 1 m
  EXPECT_FALSE(cm->IsLethal({20, 25}));  // 1.25 m
  EXPECT_TRUE(cm->IsLethal({23, 22}));   // hypot(3, 2) * 0.25 = 0.90 m
  EXPECT_FALSE(cm->IsLethal({23, 23}));  // 1.06 m
  EXPECT_FLOAT_EQ(cm->Clearance({20, 28}), 2.0f);
  EXPECT_FLOAT_EQ(cm->Clearance({23, 24}), 1.25f);
  EXPECT_EQ(cm->Cost({0, 0}), 1.0f);
  EXPECT_EQ(cm->Cost({20, 22}), kLethalCost);
  EXPECT_EQ(cm->PlainCost({20, 22}), kLethalCost);
  EXPECT_EQ(cm->Component({0, 0}), cm->Component({39, 39}));
  EXPECT_EQ(cm->Component({20, 20}), 0);
  const Layer cost = cm->CostLayer(true);
  EXPECT_EQ(cost.at(0, 0), 1.0f);
  EXPECT_TRUE(std::isinf(cost.at(20, 20)));
}

TEST(CostmapTest, SlopeAndSemanticCostAndComponents) {
  const SiteGrid g = Grid(40, 60);
  Layer height(40, 60, 0.0f);
  for (int r = 0; r < 40; ++r)
    for (int c = 40; c < 60; ++c) height.at(r, c) = 0.25f * (c - 40);  // 45 deg ramp
  const Layer slope = SlopeDegrees(height, 0.25);
  EXPECT_NEAR(slope.at(10, 10), 0.0f, 1e-5);
  EXPECT_NEAR(slope.at(10, 50), 45.0f, 1e-4);
  Layer obj(40, 60, kMissing);
  FillRect(obj, 0, 20, 40, 21, 3.0f);  // wall: two components on the flat part
  Layer pot(40, 60, 0.0f);
  FillRect(pot, 0, 0, 10, 10, 0.5f);
  const fuse::SemanticMap sm =
      MakeSemantic(g, {{ObjectClass::kConstructionMaterial, pot}, {ObjectClass::kNoise, pot}});
  CostmapParams p;
  p.inflation_radius_m = 0.0;
  p.semantic_weight = 2.0;
  p.occupied_threshold = 0.5f;
  auto cm = Costmap::Build(g, {&obj, 0.5f, &slope}, &sm, p);
  ASSERT_TRUE(cm.ok()) << cm.status();
  EXPECT_TRUE(cm->flags({10, 50}) & Costmap::kSteep);
  EXPECT_FALSE(cm->flags({10, 30}) & Costmap::kSteep);
  EXPECT_FLOAT_EQ(cm->Cost({5, 5}), 2.0f);  // 1 + 2 * 0.5; noise has weight 0
  EXPECT_TRUE(cm->IsOccupiedArea({5, 5}));
  EXPECT_FALSE(cm->IsOccupiedArea({15, 5}));
  EXPECT_NE(cm->Component({5, 5}), cm->Component({5, 30}));
  EXPECT_GT(cm->Component({5, 30}), 0);
}

TEST(CostmapTest, RejectsMismatchedLayers) {
  const SiteGrid g = Grid(10, 10);
  Layer small(5, 5, kMissing);
  EXPECT_FALSE(Costmap::Build(g, {&small}, nullptr).ok());
  EXPECT_FALSE(Costmap::Build(g, {nullptr}, nullptr).ok());
  CostmapParams p;
  p.max_slope_deg = 0.0;
  Layer ok(10, 10, kMissing);
  EXPECT_FALSE(Costmap::Build(g, {&ok}, nullptr, p).ok());
}

// A corridor with an L-bend and a pillar; the smoothed path must stay collision-free.
TEST(SmoothingTest, StaysCollisionFreeAndShortens) {
  const SiteGrid g = Grid(120, 120);
  Layer obj(120, 120, kMissing);
  FillRect(obj, 30, 0, 40, 90, 1.0f);    // wall with a gap on the east
  FillRect(obj, 80, 30, 90, 120, 1.0f);  // wall with a gap on the west
  FillRect(obj, 55, 55, 65, 65, 1.0f);   // pillar
  CostmapParams p;
  p.inflation_radius_m = 1.0;
  auto cm = Costmap::Build(g, {&obj}, nullptr, p);
  ASSERT_TRUE(cm.ok());
  PlannerWorkspace ws;
  PathRequest req;
  req.start = g.CellCenter({5, 5});
  req.goal = g.CellCenter({115, 115});
  auto rep = PlanPath(*cm, req, ws);
  ASSERT_TRUE(rep.ok()) << rep.status();
  const PlannedPath& path = rep->semantic;
  ASSERT_GE(path.waypoints.size(), 3u);
  EXPECT_EQ(path.waypoints.front(), req.start);
  EXPECT_EQ(path.waypoints.back(), req.goal);
  for (std::size_t i = 1; i < path.waypoints.size(); ++i)
    ASSERT_TRUE(SegmentFree(*cm, path.waypoints[i - 1], path.waypoints[i], 0.0)) << i;
  // Independent check: dense samples (offset from cell corners) never land on a lethal cell.
  for (std::size_t i = 1; i < path.waypoints.size(); ++i) {
    const WorldPoint a = path.waypoints[i - 1], b = path.waypoints[i];
    for (int k = 0; k < 997; ++k) {
      const double t = (k + 0.37) / 997.0;
      const auto c = g.CellAt({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)});
      ASSERT_TRUE(c.has_value());
      ASSERT_FALSE(cm->IsLethal(*c)) << "segment " << i;
    }
  }
  EXPECT_LT(path.smoothed_length_m, path.length_m * 1.02);
  // Smoothing changed the shape: some waypoint is off the cell centres.
  bool moved = false;
  for (const WorldPoint& w : path.waypoints) {
    const WorldPoint c = g.CellCenter(*g.CellAt(w));
    moved |= std::hypot(w.x - c.x, w.y - c.y) > 1e-3;
  }
  EXPECT_TRUE(moved);
  ASSERT_TRUE(rep->obstacle_only.has_value());
  EXPECT_NEAR(rep->obstacle_only->length_m, path.length_m, 1e-9);  // no semantic layer
}

TEST(PathPlannerTest, WorldFailuresAndOccupiedShare) {
  const SiteGrid g = Grid(60, 100);
  Layer obj(60, 100, kMissing);
  obj.at(30, 80) = 1.0f;
  Layer pot(60, 100, 0.0f);
  FillRect(pot, 10, 40, 50, 60, 1.0f);
  const fuse::SemanticMap sm = MakeSemantic(g, {{ObjectClass::kSediment, pot}});
  auto cm = Costmap::Build(g, {&obj}, &sm, {});
  ASSERT_TRUE(cm.ok());
  PlannerWorkspace ws;
  PathRequest req;
  req.start = g.CellCenter({30, 5});
  req.goal = g.CellCenter({30, 95});
  auto rep = PlanPath(*cm, req, ws);
  ASSERT_TRUE(rep.ok()) << rep.status();
  EXPECT_EQ(rep->semantic.occupied_share, 0.0);
  EXPECT_LT(rep->semantic.smoothed_occupied_share, 0.01);  // corner touches only
  ASSERT_TRUE(rep->obstacle_only);
  EXPECT_NEAR(rep->obstacle_only->occupied_share, 20.0 / 90.0, 0.03);
  EXPECT_GT(rep->semantic.length_m, rep->obstacle_only->length_m);
  EXPECT_LT(rep->semantic.cost, rep->obstacle_only->cost);
  PathRequest bad = req;
  bad.start = {0.0, 0.0};
  EXPECT_EQ(GetPlanFailure(PlanPath(*cm, bad, ws).status()), PlanFailure::kStartOutside);
  bad = req;
  bad.goal = {req.goal.x + 100.0, req.goal.y};
  EXPECT_EQ(GetPlanFailure(PlanPath(*cm, bad, ws).status()), PlanFailure::kGoalOutside);
  bad = req;
  bad.goal = g.CellCenter({30, 80});
  EXPECT_EQ(GetPlanFailure(PlanPath(*cm, bad, ws).status()), PlanFailure::kGoalOccupied);
  bad = req;
  bad.start = g.CellCenter({30, 81});
  EXPECT_EQ(GetPlanFailure(PlanPath(*cm, bad, ws).status()), PlanFailure::kStartOccupied);
  CancelToken t;
  t.Cancel();
  EXPECT_EQ(GetPlanFailure(PlanPath(*cm, req, ws, t).status()), PlanFailure::kCancelled);
}

// Roads from the orthophoto: a U-shaped road (rows 40-43 from column 5 to 95, and up at
// both ends) around a straight off-road line of 90 cells at 1 m. Off road costs 1.5 per
// metre, so the road's ~110 m (cost ~110) beat the straight 90 m (cost 135); at
// off_road_cost 0.1 the straight line (cost 99) wins again.
TEST(PathPlannerTest, RoadsLowerTheCostOfTheirCells) {
  const SiteGrid g = Grid(60, 100, 1.0);
  Layer obj(60, 100, kMissing);
  Layer road(60, 100, 0.0f);
  FillRect(road, 40, 3, 44, 97, 1.0f);
  FillRect(road, 28, 3, 44, 7, 1.0f);
  FillRect(road, 28, 93, 44, 97, 1.0f);
  road.at(0, 0) = kMissing;  // unknown cells cost nothing extra
  CostmapParams params;
  params.inflation_radius_m = 0.0;
  auto cm = Costmap::Build(g, {&obj, 0.5f, nullptr, &road}, nullptr, params);
  ASSERT_TRUE(cm.ok()) << cm.status();
  EXPECT_TRUE(cm->IsRoad({41, 50}));
  EXPECT_FALSE(cm->IsRoad({30, 50}));
  EXPECT_FLOAT_EQ(cm->Cost({30, 50}), 1.5f);
  EXPECT_FLOAT_EQ(cm->Cost({41, 50}), 1.0f);
  EXPECT_FLOAT_EQ(cm->Cost({0, 0}), 1.0f);
  PlannerWorkspace ws;
  PathRequest req;
  req.start = g.CellCenter({30, 5});
  req.goal = g.CellCenter({30, 95});
  req.smooth = false;
  auto rep = PlanPath(*cm, req, ws);
  ASSERT_TRUE(rep.ok()) << rep.status();
  EXPECT_GT(rep->semantic.smoothed_road_share, 0.95);
  EXPECT_GT(rep->semantic.length_m, 100.0);
  ASSERT_TRUE(rep->obstacle_only);
  EXPECT_NEAR(rep->obstacle_only->length_m, 90.0, 1e-6);
  EXPECT_LT(rep->obstacle_only->smoothed_road_share, 0.05);
  params.off_road_cost = 0.1;
  cm = Costmap::Build(g, {&obj, 0.5f, nullptr, &road}, nullptr, params);
  ASSERT_TRUE(cm.ok());
  rep = PlanPath(*cm, req, ws);
  ASSERT_TRUE(rep.ok());
  EXPECT_NEAR(rep->semantic.length_m, 90.0, 1e-6);
  params.off_road_cost = -1.0;
  EXPECT_FALSE(Costmap::Build(g, {&obj, 0.5f, nullptr, &road}, nullptr, params).ok());
  Layer small(10, 10, 1.0f);
  EXPECT_FALSE(Costmap::Build(g, {&obj, 0.5f, nullptr, &small}, nullptr, {}).ok());
}

}  // namespace
}  // namespace digmap::plan

namespace digmap::plan {
namespace {

TEST(SegmentFreeTest, ExactTraversal) {
  const SiteGrid g = testing::Grid(20, 20);
  Layer obj(20, 20, kMissing);
  obj.at(10, 10) = 1.0f;
  CostmapParams p;
  p.inflation_radius_m = 0.0;
  auto cm = Costmap::Build(g, {&obj}, nullptr, p);
  ASSERT_TRUE(cm.ok());
  // Horizontal through the obstacle row vs one row above.
  EXPECT_FALSE(SegmentFree(*cm, g.CellCenter({10, 2}), g.CellCenter({10, 18}), 0));
  EXPECT_TRUE(SegmentFree(*cm, g.CellCenter({9, 2}), g.CellCenter({9, 18}), 0));
  // A shallow line that crosses the obstacle cell's interior.
  EXPECT_FALSE(SegmentFree(*cm, g.CellCenter({9, 2}), g.CellCenter({11, 18}), 0));
  // Diagonal through the obstacle's corner only touches it at a point.
  EXPECT_TRUE(SegmentFree(*cm, g.CellCenter({9, 10}), g.CellCenter({10, 11}), 0));
  EXPECT_TRUE(SegmentFree(*cm, g.CellCenter({9, 9}), g.CellCenter({8, 10}), 0));
  EXPECT_FALSE(SegmentFree(*cm, g.CellCenter({9, 9}), g.CellCenter({11, 11}), 0));
  // Outside the grid.
  EXPECT_FALSE(SegmentFree(*cm, g.CellCenter({0, 0}), {g.origin_x - 1.0, g.origin_y}, 0));
}

}  // namespace
}  // namespace digmap::plan

namespace digmap::plan {
namespace {

TEST(SmoothedSlopeTest, NoiseOnFlatGroundReadsFlatAndARampKeepsItsSlope) {
  Layer noisy(60, 60), ramp(60, 60);
  std::uint32_t seed = 12345;
  for (int r = 0; r < 60; ++r)
    for (int c = 0; c < 60; ++c) {
      seed = seed * 1664525u + 1013904223u;
      noisy.at(r, c) = 0.03f * ((static_cast<float>(seed >> 8) / 16777216.0f) * 2.0f - 1.0f) * 1.7f;
      ramp.at(r, c) = 0.25f * 0.2f * c;  // 0.2 m per metre: atan(0.2) = 11.31 deg
    }
  const Layer raw = SlopeDegrees(noisy, 0.25);
  const Layer smooth = SmoothedSlopeDegrees(noisy, 0.25, 1.25);
  float raw_max = 0, smooth_max = 0;
  for (int r = 5; r < 55; ++r)
    for (int c = 5; c < 55; ++c) {
      raw_max = std::max(raw_max, raw.at(r, c));
      smooth_max = std::max(smooth_max, smooth.at(r, c));
    }
  EXPECT_GT(raw_max, 8.0f);
  EXPECT_LT(smooth_max, 4.0f);
  EXPECT_NEAR(SmoothedSlopeDegrees(ramp, 0.25).at(30, 30), 11.31f, 0.05f);
}

}  // namespace
}  // namespace digmap::plan
