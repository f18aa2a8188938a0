// Tests for world <-> cell conversions of the site grid.
#include "core/grid/site_grid.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace digmap {
namespace {

SiteGrid RealisticGrid() {
  SiteGrid g;
  g.crs = "EPSG:6691";
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.cell_size = 0.25;
  g.rows = 400;  // 100 m north-south
  g.cols = 800;  // 200 m east-west
  return g;
}

TEST(SiteGridTest, ValidatesFields) {
  EXPECT_TRUE(RealisticGrid().Validate().ok());
  auto g = RealisticGrid();
  g.cell_size = 0;
  EXPECT_EQ(g.Validate().code(), absl::StatusCode::kInvalidArgument);
  g = RealisticGrid();
  g.rows = 0;
  EXPECT_FALSE(g.Validate().ok());
  g = RealisticGrid();
  g.origin_x = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(g.Validate().ok());
  g = RealisticGrid();
  g.crs = "";
  EXPECT_FALSE(g.Validate().ok());
}

TEST(SiteGridTest, CellCenterAtWorldMagnitude) {
  const SiteGrid g = RealisticGrid();
  // Row 0 is the north edge: the top-left cell centre.
  const WorldPoint nw = g.CellCenter({0, 0});
  EXPECT_DOUBLE_EQ(nw.x, 381000.125);
  EXPECT_DOUBLE_EQ(nw.y, 3951000.0 + 100.0 - 0.125);
  const WorldPoint se = g.CellCenter({399, 799});
  EXPECT_DOUBLE_EQ(se.x, 381000.0 + 200.0 - 0.125);
  EXPECT_DOUBLE_EQ(se.y, 3951000.125);
}

TEST(SiteGridTest, CoordinatesThatFloat32WouldRound) {
  const SiteGrid g = RealisticGrid();
  // x = 381000.125 and y = 3951000.375 are exact in float64; float32 steps here are
  // 0.03125 m (x) and 0.25 m (y), so y would round onto a cell edge.
  const WorldPoint p{381000.125, 3951000.375};
  ASSERT_NE(static_cast<double>(static_cast<float>(p.y)), p.y);
  auto c = g.CellAt(p);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->col, 0);
  EXPECT_EQ(c->row, 398);  // 0.375 m above the south edge: second row from the bottom
  const WorldPoint back = g.CellCenter(*c);
  EXPECT_DOUBLE_EQ(back.x, 381000.125);
  EXPECT_DOUBLE_EQ(back.y, 3951000.375);
}

TEST(SiteGridTest, RoundTripEveryCellCenter) {
  const SiteGrid g = RealisticGrid();
  for (int r = 0; r < g.rows; r += 7) {
    for (int c = 0; c < g.cols; c += 11) {
      auto back = g.CellAt(g.CellCenter({r, c}));
      ASSERT_TRUE(back.has_value());
      EXPECT_EQ(*back, (CellIndex{r, c}));
    }
  }
}

TEST(SiteGridTest, EdgesBelongEastAndSouth) {
  const SiteGrid g = RealisticGrid();
  // A vertical cell edge x = origin + 0.25 belongs to column 1.
  EXPECT_EQ(g.CellAt({381000.25, 3951050.1})->col, 1);
  // The horizontal edge 0.25 m below the north edge belongs to row 1.
  EXPECT_EQ(g.CellAt({381000.1, 3951100.0 - 0.25})->row, 1);
  // Raster (GDAL pixel) convention: the west and north site edges are inside, the east and
  // south edges are not.
  EXPECT_TRUE(g.CellAt({381000.0, 3951100.0}).has_value());
  EXPECT_FALSE(g.CellAt({381200.0, 3951050.0}).has_value());
  EXPECT_FALSE(g.CellAt({381000.0, 3951000.0}).has_value());
  EXPECT_TRUE(g.CellAt({381000.0, 3951000.0 + 1e-9}).has_value());
}

TEST(SiteGridTest, CheckedRejectsOutsideAndNonFinite) {
  const SiteGrid g = RealisticGrid();
  EXPECT_FALSE(g.CellAt({380999.99, 3951050.0}).has_value());
  EXPECT_FALSE(g.CellAt({381100.0, 3950999.99}).has_value());
  EXPECT_FALSE(g.CellAt({std::nan(""), 3951050.0}).has_value());
  EXPECT_FALSE(g.CellAt({1e300, 1e300}).has_value());
  EXPECT_FALSE(g.CellAt({std::numeric_limits<double>::infinity(), 0}).has_value());
}

TEST(SiteGridTest, UncheckedGivesOutsideKeys) {
  const SiteGrid g = RealisticGrid();
  const CellIndex c = g.CellAtUnchecked({381000.0 - 0.1, 3951000.0 - 0.1});
  EXPECT_EQ(c.col, -1);
  EXPECT_EQ(c.row, 400);
  EXPECT_FALSE(g.Contains(c));
}

TEST(SiteGridTest, GeoTransformIsNorthUp) {
  const auto gt = RealisticGrid().GeoTransform();
  EXPECT_DOUBLE_EQ(gt[0], 381000.0);
  EXPECT_DOUBLE_EQ(gt[1], 0.25);
  EXPECT_DOUBLE_EQ(gt[3], 3951100.0);
  EXPECT_DOUBLE_EQ(gt[5], -0.25);
}

TEST(SiteGridTest, LinearIndexRoundTrip) {
  const SiteGrid g = RealisticGrid();
  const CellIndex c{123, 456};
  EXPECT_EQ(g.FromLinear(g.LinearIndex(c)), c);
  EXPECT_EQ(g.num_cells(), 320000);
}

}  // namespace
}  // namespace digmap
