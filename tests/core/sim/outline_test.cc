// Tests of the cell-outline tracer.
#include "core/sim/outline.h"

#include <gtest/gtest.h>

#include <cmath>

namespace digmap::sim {
namespace {

SiteGrid Grid() {
  SiteGrid g;
  g.origin_x = 1000.0;
  g.origin_y = 2000.0;
  g.cell_size = 0.5;
  g.rows = 10;
  g.cols = 10;
  return g;
}

TEST(OutlineTest, SingleCellIsASquare) {
  const Polygon p = TraceCellOutline(Grid(), {{9, 0}});
  ASSERT_EQ(p.size(), 4u);
  EXPECT_DOUBLE_EQ(std::abs(SignedArea(p)), 0.25);
  EXPECT_TRUE(PolygonContains(p, {1000.25, 2000.25}));
}

TEST(OutlineTest, LShapeHasSixVertices) {
  // Cells (0,0), (1,0), (1,1): an L.
  const Polygon p = TraceCellOutline(Grid(), {{0, 0}, {1, 0}, {1, 1}});
  EXPECT_EQ(p.size(), 6u);
  EXPECT_DOUBLE_EQ(std::abs(SignedArea(p)), 3 * 0.25);
}

TEST(OutlineTest, DiagonalPiecesStayApartAndLargestWins) {
  // A 2x2 block and a diagonal single cell.
  const Polygon p = TraceCellOutline(Grid(), {{0, 0}, {0, 1}, {1, 0}, {1, 1}, {2, 2}});
  EXPECT_EQ(p.size(), 4u);
  EXPECT_DOUBLE_EQ(std::abs(SignedArea(p)), 4 * 0.25);
}

TEST(OutlineTest, EmptyGivesEmpty) { EXPECT_TRUE(TraceCellOutline(Grid(), {}).empty()); }

}  // namespace
}  // namespace digmap::sim
