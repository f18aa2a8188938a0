// Parking suggestion on hand-made maps: inside the area, free, reachable, typed outcomes.
#include "core/plan/parking.h"

#include <gtest/gtest.h>

#include "core/grid/region.h"
#include "test_maps.h"

namespace digmap::plan {
namespace {

using testing::FillRect;
using testing::Grid;
using testing::MakeSemantic;

struct Scene {
  SiteGrid grid = Grid(200, 240);  // 50 x 60 m
  Layer objects{200, 240, kMissing};
  Layer potential{200, 240, 0.0f};
};

Scene BaseScene() {
  Scene s;
  // Dump-truck area: 30 x 10 m (east-west), potential peaking in the middle.
  for (int r = 60; r < 100; ++r)
    for (int c = 60; c < 180; ++c)
      s.potential.at(r, c) = 0.5f + 0.4f * (1.0f - std::abs(c - 120) / 60.0f);
  return s;
}

ParkingRequest Request(const Scene& s) {
  ParkingRequest q;
  q.vehicle = {ObjectClass::kDumpTruck, 7.0, 2.5, 0.5};
  q.start = s.grid.CellCenter({190, 10});
  return q;
}

absl::StatusOr<ParkingResult> RunParking(const Scene& s, const ParkingRequest& q, double max_slope = 15.0,
                                  const Layer* slope = nullptr) {
  const fuse::SemanticMap sm = MakeSemantic(s.grid, {{ObjectClass::kDumpTruck, s.potential}});
  CostmapParams p;
  p.inflation_radius_m = q.vehicle.half_width_m();
  p.max_slope_deg = max_slope;
  auto cm = Costmap::Build(s.grid, {&s.objects, 0.5f, slope}, &sm, p);
  if (!cm.ok()) return cm.status();
  return SuggestParking(*cm, sm, q);
}

TEST(ParkingTest, BestPoseIsFreeInsideTheAreaAlongItsAxis) {
  Scene s = BaseScene();
  FillRect(s.objects, 70, 110, 90, 130, 2.0f);  // a parked truck on the hottest spot
  auto res = RunParking(s, Request(s));
  ASSERT_TRUE(res.ok()) << res.status();
  ASSERT_EQ(res->outcome, ParkingOutcome::kOk) << res->explanation;
  // With the 2.5 m region inset only one pose fits on each side of the parked truck.
  ASSERT_EQ(res->poses.size(), 2u);
  for (const ParkingPose& p : res->poses) {
    const CellIndex c = *s.grid.CellAt(p.position);
    EXPECT_GE(c.row, 60);
    EXPECT_LT(c.row, 100);
    EXPECT_GE(c.col, 60);
    EXPECT_LT(c.col, 180);
    EXPECT_NEAR(p.yaw, 0.0, 1e-6);
    EXPECT_FALSE(p.reasons.empty());
    ForEachCellInBox(s.grid, p.footprint, [&](CellIndex f) {
      EXPECT_TRUE(IsMissing(s.objects.at(f))) << "footprint on an object";
    });
    EXPECT_DOUBLE_EQ(p.footprint.length, 8.0);
    EXPECT_DOUBLE_EQ(p.footprint.width, 3.5);
  }
  EXPECT_GE(res->poses[0].score, res->poses[1].score);
  // One west and one east of the truck.
  EXPECT_LT(std::min(s.grid.CellAt(res->poses[0].position)->col, s.grid.CellAt(res->poses[1].position)->col), 110);
  EXPECT_GT(std::max(s.grid.CellAt(res->poses[0].position)->col, s.grid.CellAt(res->poses[1].position)->col), 130);
  EXPECT_GT(res->rejected_outside_region, 0);
  // Close to the hot middle, but not on the parked truck.
  EXPECT_GT(res->poses[0].mean_potential, 0.65f);
  EXPECT_LT(std::abs(s.grid.CellAt(res->poses[0].position)->col - 120), 32);
  EXPECT_GT(res->rejected_object, 0);
  for (std::size_t i = 0; i < res->poses.size(); ++i)
    for (std::size_t j = i + 1; j < res->poses.size(); ++j)
      EXPECT_GE(std::hypot(res->poses[i].position.x - res->poses[j].position.x,
                           res->poses[i].position.y - res->poses[j].position.y),
                3.5 - 1e-9);
}

TEST(ParkingTest, TargetPullsThePoseTowardsIt) {
  Scene s = BaseScene();
  ParkingRequest q = Request(s);
  q.target = s.grid.CellCenter({80, 175});  // e.g. a backhoe at the east end
  q.target_weight_per_m = 0.05;
  auto res = RunParking(s, q);
  ASSERT_TRUE(res.ok());
  ASSERT_EQ(res->outcome, ParkingOutcome::kOk);
  EXPECT_LT(res->poses[0].distance_to_target_m, 10.0);
  EXPECT_GT(res->poses[0].position.x, s.grid.CellCenter({0, 140}).x);
}

// With allow_outside_area off: only poses inside the usual area, typed outcomes otherwise.
ParkingRequest StrictRequest(const Scene& s) {
  ParkingRequest q = Request(s);
  q.allow_outside_area = false;
  return q;
}

TEST(ParkingTest, AGoalComesWhenTheAreaIsFullOrFenced) {
  // The controller asks for a goal: with the usual area covered, a free reachable pose next
  // to it comes back, marked outside the area, with why.
  Scene s = BaseScene();
  FillRect(s.objects, 50, 50, 110, 190, 1.0f);
  auto res = RunParking(s, Request(s));
  ASSERT_TRUE(res.ok()) << res.status();
  ASSERT_EQ(res->outcome, ParkingOutcome::kOk) << res->explanation;
  ASSERT_FALSE(res->poses.empty());
  for (const ParkingPose& p : res->poses) {
    EXPECT_EQ(p.placement, ParkingPose::Placement::kOutsideArea);
    EXPECT_GT(p.distance_to_area_m, 0.0);
    EXPECT_LE(p.distance_to_area_m, Request(s).around_area_m);
    EXPECT_NE(p.reasons.find("outside"), std::string::npos) << p.reasons;
    ForEachCellInBox(s.grid, p.footprint, [&](CellIndex c) {
      EXPECT_FALSE(s.objects.at(c) > 0.0f) << "footprint on an object";
    });
  }
  EXPECT_NE(res->explanation.find("no free reachable pose inside"), std::string::npos)
      << res->explanation;
  // Poses hug the area: the best one is within a few metres of it.
  EXPECT_LT(res->poses[0].distance_to_area_m, 10.0);

  // Fenced: the inside is unreachable, so the pose is outside the fence, reachable.
  Scene f = BaseScene();
  FillRect(f.objects, 40, 40, 42, 200, 1.0f);
  FillRect(f.objects, 118, 40, 120, 200, 1.0f);
  FillRect(f.objects, 40, 40, 120, 42, 1.0f);
  FillRect(f.objects, 40, 198, 120, 200, 1.0f);
  auto fenced = RunParking(f, Request(f));
  ASSERT_TRUE(fenced.ok());
  ASSERT_EQ(fenced->outcome, ParkingOutcome::kOk) << fenced->explanation;
  EXPECT_EQ(fenced->poses[0].placement, ParkingPose::Placement::kOutsideArea);
}

// A start boxed in (a pen of objects around it, like trucks queued at the gate) still gets a
// goal: from the nearest cell of the open ground, which the answer names; without the retry
// the answer is kNoReachablePose.
TEST(ParkingTest, ABoxedInStartGetsAGoalFromTheNearestOpenGround) {
  Scene s = BaseScene();
  FillRect(s.objects, 178, 0, 180, 24, 1.0f);   // the pen's north wall
  FillRect(s.objects, 178, 22, 200, 24, 1.0f);  // east wall (the site's edges close it)
  ParkingRequest q = Request(s);                // the start (190, 10) is inside the pen
  auto res = RunParking(s, q);
  ASSERT_TRUE(res.ok()) << res.status();
  ASSERT_EQ(res->outcome, ParkingOutcome::kOk) << res->explanation;
  ASSERT_TRUE(res->boxed_in_start.has_value());
  const WorldPoint open = *res->boxed_in_start;
  const double moved = std::hypot(open.x - q.start.x, open.y - q.start.y);
  EXPECT_GT(moved, 2.0);   // beyond the east wall and its inflation
  EXPECT_LT(moved, 10.0);  // the nearest open cell, not anywhere
  EXPECT_NE(res->explanation.find("boxed in"), std::string::npos);
  for (const ParkingPose& p : res->poses) {
    EXPECT_NE(p.reasons.find("boxed in"), std::string::npos);
    EXPECT_EQ(p.placement, ParkingPose::Placement::kInsideArea);
  }
  q.boxed_in_search_m = 0.0;
  auto strict = RunParking(s, q);
  ASSERT_TRUE(strict.ok());
  EXPECT_EQ(strict->outcome, ParkingOutcome::kNoReachablePose);
  EXPECT_FALSE(strict->boxed_in_start.has_value());
  q.boxed_in_search_m = -1.0;
  EXPECT_EQ(RunParking(s, q).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ParkingTest, TypedOutcomesWhenNothingFits) {
  {
    Scene s = BaseScene();
    FillRect(s.objects, 50, 50, 110, 190, 1.0f);  // the whole area is covered
    auto res = RunParking(s, StrictRequest(s));
    ASSERT_TRUE(res.ok());
    EXPECT_EQ(res->outcome, ParkingOutcome::kNoFreePose);
    EXPECT_TRUE(res->poses.empty());
    EXPECT_NE(res->explanation.find("object"), std::string::npos);
  }
  {
    Scene s = BaseScene();
    // A closed fence around the area: free inside, unreachable from the start.
    FillRect(s.objects, 40, 40, 42, 200, 1.0f);
    FillRect(s.objects, 118, 40, 120, 200, 1.0f);
    FillRect(s.objects, 40, 40, 120, 42, 1.0f);
    FillRect(s.objects, 40, 198, 120, 200, 1.0f);
    auto res = RunParking(s, StrictRequest(s));
    ASSERT_TRUE(res.ok());
    EXPECT_EQ(res->outcome, ParkingOutcome::kNoReachablePose);
    EXPECT_GT(res->rejected_unreachable, 0);
  }
  {
    Scene s = BaseScene();
    Layer slope(200, 240, 30.0f);  // everything too steep
    auto res = RunParking(s, Request(s), 15.0, &slope);
    ASSERT_TRUE(res.ok());
    EXPECT_EQ(res->outcome, ParkingOutcome::kStartBlocked);
    Layer slope2(200, 240, 0.0f);
    FillRect(slope2, 50, 50, 110, 190, 30.0f);
    auto res2 = RunParking(s, StrictRequest(s), 15.0, &slope2);
    ASSERT_TRUE(res2.ok());
    EXPECT_EQ(res2->outcome, ParkingOutcome::kNoFreePose);
    EXPECT_GT(res2->rejected_steep, 0);
  }
  {
    Scene s = BaseScene();
    ParkingRequest q = Request(s);
    q.vehicle.object_class = ObjectClass::kPersonalVehicle;
    auto res = RunParking(s, q);
    ASSERT_TRUE(res.ok());
    EXPECT_EQ(res->outcome, ParkingOutcome::kNoRegion);
    EXPECT_EQ(ParkingOutcomeName(res->outcome), "no_region");
  }
  {
    Scene s = BaseScene();
    ParkingRequest q = Request(s);
    q.vehicle.length_m = -1;
    EXPECT_EQ(RunParking(s, q).status().code(), absl::StatusCode::kInvalidArgument);
  }
}

}  // namespace
}  // namespace digmap::plan
