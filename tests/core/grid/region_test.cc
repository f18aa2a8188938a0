// Tests for region iteration.
#include "core/grid/region.h"

#include <set>
#include <utility>

#include <gtest/gtest.h>

namespace digmap {
namespace {

SiteGrid UnitGrid() {
  SiteGrid g;
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.cell_size = 1.0;
  g.rows = 20;
  g.cols = 20;
  return g;
}

TEST(RegionTest, RectIsClipped) {
  int n = 0;
  ForEachCellInRect(UnitGrid(), -5, -5, 2, 3, [&](CellIndex) { ++n; });
  EXPECT_EQ(n, 2 * 3);
}

TEST(RegionTest, CircleMatchesBruteForce) {
  const SiteGrid g = UnitGrid();
  const WorldPoint c{381007.3, 3951011.8};
  const double radius = 4.2;
  std::set<std::pair<int, int>> expected;
  for (int r = 0; r < g.rows; ++r)
    for (int col = 0; col < g.cols; ++col) {
      const auto p = g.CellCenter({r, col});
      if (std::hypot(p.x - c.x, p.y - c.y) <= radius) expected.insert({r, col});
    }
  std::set<std::pair<int, int>> got;
  ForEachCellInCircle(g, c, radius, [&](CellIndex k) { EXPECT_TRUE(got.insert({k.row, k.col}).second); });
  EXPECT_EQ(got, expected);
  EXPECT_GT(expected.size(), 40u);
}

TEST(RegionTest, AxisAlignedSquarePolygon) {
  const SiteGrid g = UnitGrid();
  // Square from local (2, 3) to (6, 8) metres: 4 x 5 cell centres inside.
  const Polygon square = {{381002.0, 3951003.0},
                          {381006.0, 3951003.0},
                          {381006.0, 3951008.0},
                          {381002.0, 3951008.0}};
  const auto cells = CellsInPolygon(g, square);
  EXPECT_EQ(cells.size(), 20u);
  for (const auto& c : cells) EXPECT_TRUE(PolygonContains(square, g.CellCenter(c)));
}

TEST(RegionTest, RotatedBoxMatchesContains) {
  const SiteGrid g = UnitGrid();
  const OrientedBox box{{381010.0, 3951010.0}, 9.0, 3.0, 0.6};
  std::set<std::pair<int, int>> got;
  ForEachCellInBox(g, box, [&](CellIndex k) { got.insert({k.row, k.col}); });
  std::size_t expected = 0;
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      if (box.Contains(g.CellCenter({r, c}))) {
        ++expected;
        EXPECT_TRUE(got.count({r, c})) << r << "," << c;
      }
    }
  EXPECT_EQ(got.size(), expected);
  EXPECT_NEAR(static_cast<double>(expected), 27.0, 4.0);  // area 27 m^2 at 1 m cells
}

}  // namespace
}  // namespace digmap
