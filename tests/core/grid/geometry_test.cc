// Tests for polygon and oriented-box geometry.
#include "core/grid/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace digmap {
namespace {

TEST(GeometryTest, AreaAtWorldMagnitude) {
  const Polygon sq = {{381000.0, 3951000.0}, {381010.0, 3951000.0},
                      {381010.0, 3951010.0}, {381000.0, 3951010.0}};
  EXPECT_DOUBLE_EQ(SignedArea(sq), 100.0);
  Polygon cw(sq.rbegin(), sq.rend());
  EXPECT_DOUBLE_EQ(SignedArea(cw), -100.0);
}

TEST(GeometryTest, PolygonContains) {
  const Polygon tri = {{0, 0}, {4, 0}, {0, 4}};
  EXPECT_TRUE(PolygonContains(tri, {1, 1}));
  EXPECT_FALSE(PolygonContains(tri, {3, 3}));
}

// A 10 m x 5 m rectangle on a 0.5 m grid, its edges on cell edges: exactly 20 x 10 cells,
// rows 2..11 from the north and columns 4..23.
TEST(GeometryTest, CellsInRectangleAreExactlyTheCoveredCells) {
  SiteGrid grid;
  grid.origin_x = 381000.0;
  grid.origin_y = 3951000.0;
  grid.cell_size = 0.5;
  grid.rows = 20;
  grid.cols = 40;
  const Polygon rect = {
      {381002.0, 3951004.0}, {381012.0, 3951004.0}, {381012.0, 3951009.0}, {381002.0, 3951009.0}};
  std::vector<std::int64_t> cells;
  ForEachCellInPolygon(grid, rect, [&](std::int64_t i) { cells.push_back(i); });
  ASSERT_EQ(cells.size(), 200u);
  EXPECT_EQ(grid.FromLinear(cells.front()), (CellIndex{2, 4}));
  EXPECT_EQ(grid.FromLinear(cells.back()), (CellIndex{11, 23}));
  // Outside the grid, or degenerate: nothing.
  const Polygon far = {{1e300, 1e300}, {1e300 + 1, 1e300}, {1e300, -1e300}};
  int n = 0;
  ForEachCellInPolygon(grid, far, [&](std::int64_t) { ++n; });
  ForEachCellInPolygon(grid, {{381002.0, 3951004.0}, {381012.0, 3951004.0}},
                       [&](std::int64_t) { ++n; });
  EXPECT_EQ(n, 0);
}

// A concave, self-crossing polygon reaching past the grid: the same cells as testing every
// centre with PolygonContains.
TEST(GeometryTest, CellsInPolygonMatchPolygonContains) {
  SiteGrid grid;
  grid.origin_x = 381000.0;
  grid.origin_y = 3951000.0;
  grid.cell_size = 0.25;
  grid.rows = 64;
  grid.cols = 80;
  const Polygon poly = {{380998.3, 3951001.1}, {381015.7, 3950995.0}, {381009.1, 3951008.2},
                        {381021.4, 3951017.9}, {381003.3, 3951013.6}, {381012.2, 3951003.3}};
  std::vector<char> found(grid.num_cells(), 0);
  ForEachCellInPolygon(grid, poly, [&](std::int64_t i) { ++found[i]; });
  int inside = 0;
  for (std::int64_t i = 0; i < grid.num_cells(); ++i) {
    const bool want = PolygonContains(poly, grid.CellCenter(grid.FromLinear(i)));
    ASSERT_EQ(found[i], want ? 1 : 0) << "cell " << i;
    inside += want;
  }
  EXPECT_GT(inside, 500);
}

TEST(GeometryTest, ConvexHullDropsInteriorAndCollinearPoints) {
  const Polygon hull = ConvexHull({{381000, 3951000}, {381004, 3951000}, {381002, 3951000},
                                   {381004, 3951003}, {381000, 3951003}, {381001, 3951001},
                                   {381004, 3951000}});
  ASSERT_EQ(hull.size(), 4u);
  EXPECT_DOUBLE_EQ(SignedArea(hull), 12.0);  // counter-clockwise
  EXPECT_EQ(ConvexHull({{1, 1}, {1, 1}}).size(), 1u);
}

TEST(GeometryTest, BoxCornersAndContains) {
  const OrientedBox box{{10.0, 20.0}, 4.0, 2.0, std::numbers::pi / 2};
  const auto c = box.Corners();
  // Length along +y: rear-right corner is at (10 + 1, 20 - 2).
  EXPECT_NEAR(c[0].x, 11.0, 1e-12);
  EXPECT_NEAR(c[0].y, 18.0, 1e-12);
  EXPECT_TRUE(box.Contains({10.0, 21.9}));
  EXPECT_FALSE(box.Contains({11.5, 20.0}));
  EXPECT_NEAR(std::abs(SignedArea(box.ToPolygon())), 8.0, 1e-9);
}

}  // namespace
}  // namespace digmap
