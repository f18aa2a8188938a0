// Known-answer tests of the per-object and per-day potential fields, eqs. (2)-(3).
#include "core/fuse/potential_field.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace digmap::fuse {
namespace {

SiteGrid Grid(int rows, int cols) {
  SiteGrid g;
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.cell_size = 0.25;
  g.rows = rows;
  g.cols = cols;
  return g;
}

Detection Obj(ObjectClass c, std::vector<CellIndex> cells) {
  Detection d;
  d.object_class = c;
  d.footprint.cells = std::move(cells);
  return d;
}

TEST(PotentialFieldTest, ObjectPotentialAtChosenDistances) {
  const PotentialParams p;
  EXPECT_DOUBLE_EQ(ObjectPotential(0.0, p), 1.0);
  EXPECT_DOUBLE_EQ(ObjectPotential(2.5, p), 1.0);
  EXPECT_DOUBLE_EQ(ObjectPotential(3.75, p), 0.5);
  EXPECT_DOUBLE_EQ(ObjectPotential(5.0, p), 0.0);
  EXPECT_DOUBLE_EQ(ObjectPotential(6.0, p), 0.0);
}

// A one-cell footprint at column 30; cells at 0, 10, 15, 20, 24 cells east are 0, 2.5,
// 3.75, 5 and 6 m away at 0.25 m cells.
TEST(PotentialFieldTest, DayFieldAtDistancesFromFootprint) {
  const SiteGrid g = Grid(40, 80);
  auto f = DayClassField(g, {Obj(ObjectClass::kDumpTruck, {{20, 30}})}, ObjectClass::kDumpTruck);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_FLOAT_EQ(f->at(20, 30), 1.0f);
  EXPECT_FLOAT_EQ(f->at(20, 40), 1.0f);
  EXPECT_FLOAT_EQ(f->at(20, 45), 0.5f);
  EXPECT_FLOAT_EQ(f->at(20, 50), 0.0f);
  EXPECT_FLOAT_EQ(f->at(20, 54), 0.0f);
  // Diagonal: (9, 12) cells = 15 cells = 3.75 m.
  EXPECT_FLOAT_EQ(f->at(29, 42), 0.5f);
  // Other classes see nothing.
  auto g2 = DayClassField(g, {Obj(ObjectClass::kDumpTruck, {{20, 30}})}, ObjectClass::kBackhoe);
  ASSERT_TRUE(g2.ok());
  EXPECT_EQ(g2->ComputeStats().max, 0.0f);
}

TEST(PotentialFieldTest, DistanceIsToNearestFootprintCell) {
  const SiteGrid g = Grid(40, 120);
  std::vector<CellIndex> bar;
  for (int c = 10; c <= 40; ++c) bar.push_back({20, c});  // a 31-cell horizontal bar
  auto f = DayClassField(g, {Obj(ObjectClass::kSediment, bar)}, ObjectClass::kSediment);
  ASSERT_TRUE(f.ok());
  EXPECT_FLOAT_EQ(f->at(35, 25), 0.5f);  // 15 cells north of the bar's middle: 3.75 m
  EXPECT_FLOAT_EQ(f->at(20, 55), 0.5f);  // 15 cells east of its end
  EXPECT_NEAR(f->at(32, 52), (5.0 - 0.25 * std::hypot(12, 12)) / 2.5, 1e-6);
}

TEST(PotentialFieldTest, TwoOverlappingObjectsCappedAtOne) {
  const SiteGrid g = Grid(40, 100);
  // Objects at columns 20 and 50 (7.5 m apart).
  const std::vector<Detection> dets = {Obj(ObjectClass::kBackhoe, {{20, 20}}),
                                       Obj(ObjectClass::kBackhoe, {{20, 50}})};
  auto f = DayClassField(g, dets, ObjectClass::kBackhoe);
  ASSERT_TRUE(f.ok());
  EXPECT_FLOAT_EQ(f->at(20, 35), 1.0f);   // 0.5 + 0.5
  EXPECT_FLOAT_EQ(f->at(20, 36), 1.0f);   // 0.4 + 0.6
  // Both at 1 near each other would sum to 2: capped.
  auto close = DayClassField(g, {Obj(ObjectClass::kBackhoe, {{20, 20}}),
                                 Obj(ObjectClass::kBackhoe, {{20, 24}})},
                             ObjectClass::kBackhoe);
  ASSERT_TRUE(close.ok());
  EXPECT_FLOAT_EQ(close->at(20, 22), 1.0f);
  // Sum below 1 stays: at column 32, 3 m from the first (0.8), 4.5 m from the second (0.2).
  EXPECT_NEAR(f->at(20, 32), 1.0f, 1e-6);
  EXPECT_NEAR(f->at(20, 8), 0.8f, 1e-6);  // only the first object (3 m)
  EXPECT_NEAR(f->at(30, 35), 2 * (5.0 - 0.25 * std::hypot(10, 15)) / 2.5, 1e-6);
}

TEST(PotentialFieldTest, FootprintAtGridEdgeAndOutside) {
  const SiteGrid g = Grid(30, 30);
  auto f = DayClassField(g, {Obj(ObjectClass::kSediment, {{0, 0}, {-5, -5}, {100, 3}})},
                         ObjectClass::kSediment);
  ASSERT_TRUE(f.ok());
  EXPECT_FLOAT_EQ(f->at(0, 15), 0.5f);
  EXPECT_FLOAT_EQ(f->at(29, 29), 0.0f);
}

// The field near column 5000 of a 5200-cell-wide grid equals a brute-force reference.
TEST(PotentialFieldTest, WideGridMatchesBruteForce) {
  const SiteGrid g = Grid(48, 5200);
  std::mt19937 rng(3);
  std::vector<CellIndex> cells;
  for (int i = 0; i < 40; ++i)
    cells.push_back({16 + static_cast<int>(rng() % 16), 4990 + static_cast<int>(rng() % 30)});
  auto f = DayClassField(g, {Obj(ObjectClass::kSediment, cells)}, ObjectClass::kSediment);
  ASSERT_TRUE(f.ok());
  const PotentialParams p;
  int checked = 0;
  for (int r = 0; r < g.rows; ++r)
    for (int c = 4900; c < 5120; ++c) {
      double best = 1e9;
      for (const CellIndex& s : cells)
        best = std::min(best, 0.25 * std::hypot(r - s.row, c - s.col));
      ASSERT_NEAR(f->at(r, c), ObjectPotential(best, p), 1e-6) << r << "," << c;
      ++checked;
    }
  EXPECT_GT(checked, 10000);
  EXPECT_EQ(f->at(30, 100), 0.0f);
}

TEST(PotentialFieldTest, RejectsBadParams) {
  PotentialParams p;
  p.full_radius_m = 6.0;
  EXPECT_FALSE(p.Validate().ok());
  EXPECT_FALSE(DayClassField(Grid(4, 4), {}, ObjectClass::kSediment, p).ok());
}

}  // namespace
}  // namespace digmap::fuse
