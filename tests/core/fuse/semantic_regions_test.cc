// Tests of semantic region extraction on hand-made fields and on fused days.
#include "core/fuse/semantic_regions.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "core/grid/region.h"

namespace digmap::fuse {
namespace {

SiteGrid Grid(int rows, int cols) {
  SiteGrid g;
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.rows = rows;
  g.cols = cols;
  return g;
}

void FillRect(Layer& l, int r0, int c0, int r1, int c1, float v) {
  for (int r = r0; r < r1; ++r)
    for (int c = c0; c < c1; ++c) l.at(r, c) = v;
}

TEST(SemanticRegionsTest, HandMadeFieldGivesTwoRegions) {
  const SiteGrid g = Grid(100, 150);
  Layer l(g.rows, g.cols, 0.0f);
  FillRect(l, 10, 20, 30, 60, 0.8f);   // 20 x 40 cells = 5 x 10 m, elongated east-west
  FillRect(l, 10, 20, 12, 22, 1.0f);   // a hotter corner inside it
  FillRect(l, 60, 100, 80, 120, 0.6f); // 5 x 5 m
  FillRect(l, 85, 10, 95, 20, 0.2f);   // below threshold
  FillRect(l, 40, 130, 42, 132, 0.9f); // 0.25 m^2 speck, dropped by min area
  RegionParams p;
  p.threshold = 0.5f;
  p.min_area_m2 = 1.0;
  auto regs = ExtractRegions(g, FusedField::FromLayer(l), ObjectClass::kDumpTruck, p);
  ASSERT_TRUE(regs.ok()) << regs.status();
  ASSERT_EQ(regs->size(), 2u);
  const SemanticRegion& a = (*regs)[0];
  EXPECT_EQ(a.object_class, ObjectClass::kDumpTruck);
  EXPECT_DOUBLE_EQ(a.area_m2, 50.0);
  EXPECT_EQ(a.cells.size(), 800u);
  EXPECT_FLOAT_EQ(a.max_potential, 1.0f);
  EXPECT_NEAR(a.mean_potential, (796 * 0.8 + 4 * 1.0) / 800, 1e-6);
  EXPECT_NEAR(a.main_axis_yaw, 0.0, 1e-9);
  EXPECT_GT(a.main_axis_length, a.minor_axis_length);
  const WorldPoint nw = g.CellCenter({10, 20}), se = g.CellCenter({29, 59});
  EXPECT_NEAR(a.centroid.x, 0.5 * (nw.x + se.x), 1e-9);
  EXPECT_NEAR(a.centroid.y, 0.5 * (nw.y + se.y), 1e-9);
  // The outline runs through the boundary cell centres: a 9.75 x 4.75 m rectangle.
  ASSERT_GE(a.outline.size(), 4u);
  double minx = 1e18, maxx = -1e18, miny = 1e18, maxy = -1e18;
  for (const WorldPoint& q : a.outline) {
    minx = std::min(minx, q.x);
    maxx = std::max(maxx, q.x);
    miny = std::min(miny, q.y);
    maxy = std::max(maxy, q.y);
  }
  EXPECT_DOUBLE_EQ(minx, nw.x);
  EXPECT_DOUBLE_EQ(maxx, se.x);
  EXPECT_DOUBLE_EQ(maxy, nw.y);
  EXPECT_DOUBLE_EQ(miny, se.y);
  EXPECT_NEAR(std::abs(SignedArea(a.outline)), 9.75 * 4.75, 1e-6);
  EXPECT_TRUE(a.holes.empty());
  EXPECT_TRUE(a.ContainsCell({15, 30}));
  ASSERT_EQ(a.edge_distance_m.size(), a.cells.size());
  for (std::size_t i = 0; i < a.cells.size(); ++i) {
    const CellIndex c = a.cells[i];
    const int d = std::min({c.row - 9, 30 - c.row, c.col - 19, 60 - c.col});
    ASSERT_FLOAT_EQ(a.edge_distance_m[i], 0.25f * d) << c.row << "," << c.col;
  }
  EXPECT_FALSE(a.ContainsCell({70, 110}));
  const SemanticRegion& b = (*regs)[1];
  EXPECT_DOUBLE_EQ(b.area_m2, 25.0);
  EXPECT_FLOAT_EQ(b.mean_potential, 0.6f);
  // Lower threshold picks up the faint blob too.
  p.threshold = 0.15f;
  auto low = ExtractRegions(g, FusedField::FromLayer(l), ObjectClass::kDumpTruck, p);
  ASSERT_TRUE(low.ok());
  EXPECT_EQ(low->size(), 3u);
}

TEST(SemanticRegionsTest, RingHasAHoleAndVerticalAxis) {
  const SiteGrid g = Grid(120, 80);
  Layer l(g.rows, g.cols, 0.0f);
  FillRect(l, 10, 20, 110, 60, 0.7f);  // 100 rows x 40 cols: long north-south
  FillRect(l, 40, 30, 60, 50, 0.0f);   // hole
  RegionParams p;
  p.threshold = 0.5f;
  auto regs = ExtractRegions(g, FusedField::FromLayer(l), ObjectClass::kSediment, p);
  ASSERT_TRUE(regs.ok());
  ASSERT_EQ(regs->size(), 1u);
  const SemanticRegion& r = (*regs)[0];
  ASSERT_EQ(r.holes.size(), 1u);
  EXPECT_NEAR(std::abs(r.main_axis_yaw), M_PI / 2, 1e-9);
  EXPECT_DOUBLE_EQ(r.area_m2, (4000 - 400) * 0.0625);
  // The hole polygon runs through the centres of the ring cells around the hole (OpenCV
  // cuts its four corners diagonally: 4 x 1/32 m^2).
  EXPECT_NEAR(std::abs(SignedArea(r.holes[0])), 5.25 * 5.25 - 0.125, 1e-6);
}

TEST(SemanticRegionsTest, RegionsFromFusedDaysCountDaysObserved) {
  const SiteGrid g = Grid(100, 100);
  auto m = FusedMap::Create(g);
  ASSERT_TRUE(m.ok());
  auto truck = [](int r, int c) {
    Detection d;
    d.object_class = ObjectClass::kDumpTruck;
    for (int dr = 0; dr < 10; ++dr)
      for (int dc = 0; dc < 30; ++dc) d.footprint.cells.push_back({r + dr, c + dc});
    return d;
  };
  ASSERT_TRUE(m->AddDay(DayId{0}, 0, {truck(40, 30)}).ok());
  ASSERT_TRUE(m->AddDay(DayId{1}, 1, {truck(44, 34)}).ok());
  ASSERT_TRUE(m->AddDay(DayId{2}, 2, {}).ok());
  RegionParams p;
  p.threshold = 0.3f;
  auto regs = ExtractRegions(*m, ObjectClass::kDumpTruck, p);
  ASSERT_TRUE(regs.ok());
  ASSERT_EQ(regs->size(), 1u);
  EXPECT_EQ((*regs)[0].days_observed, 2);
  EXPECT_NEAR((*regs)[0].max_potential, 2.0f / 3.0f, 1e-6);
  auto sm = BuildSemanticMap(*m, p);
  ASSERT_TRUE(sm.ok());
  EXPECT_EQ(sm->num_days, 3);
  ASSERT_EQ(sm->RegionsOf(ObjectClass::kDumpTruck).size(), 1u);
  EXPECT_TRUE(sm->RegionsOf(ObjectClass::kBackhoe).empty());
  EXPECT_NEAR(sm->field(ObjectClass::kDumpTruck).At(45, 40), 2.0f / 3.0f, 1e-6);
}

TEST(SemanticRegionsTest, EmptyFieldAndBadParams) {
  const SiteGrid g = Grid(10, 10);
  auto regs = ExtractRegions(g, FusedField::FromLayer(Layer(10, 10, 0.0f)), ObjectClass::kNoise);
  ASSERT_TRUE(regs.ok());
  EXPECT_TRUE(regs->empty());
  RegionParams p;
  p.threshold = 0.0f;
  EXPECT_FALSE(ExtractRegions(g, FusedField::FromLayer(Layer(10, 10, 0.0f)),
                              ObjectClass::kNoise, p).ok());
  EXPECT_FALSE(ExtractRegions(Grid(5, 5), FusedField::FromLayer(Layer(10, 10, 0.0f)),
                              ObjectClass::kNoise).ok());
}

}  // namespace
}  // namespace digmap::fuse
