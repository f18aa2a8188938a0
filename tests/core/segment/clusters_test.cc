// Object cluster extraction: points above ground, 8-connectivity, the DEM as points.
#include "core/segment/clusters.h"

#include <cmath>

#include "core/ground/ground.h"
#include "gtest/gtest.h"

namespace digmap::segment {
namespace {

SiteGrid Grid(int rows, int cols) {
  SiteGrid g;
  g.rows = rows;
  g.cols = cols;
  return g;
}

TEST(ClustersTest, TiltedPlaneWithBoxGivesOneClusterOfTheBox) {
  const SiteGrid grid = Grid(80, 100);
  LayeredRaster dem(grid);
  Layer& e = dem.Add(layers::kElevation);
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c)
      e.at(r, c) = static_cast<float>(0.06 * c - 0.04 * r);  // ~15 deg
  for (int r = 30; r < 42; ++r)
    for (int c = 40; c < 48; ++c) e.at(r, c) += 1.5f;
  const LayeredRaster* days[] = {&dem};
  auto g = ground::EstimateGround(days, ground::GroundParams());
  ASSERT_TRUE(g.ok()) << g.status();
  auto clusters = ExtractClusters(dem, (*g)[0].height_above_ground);
  ASSERT_TRUE(clusters.ok()) << clusters.status();
  ASSERT_EQ(clusters->size(), 1u);
  const Cluster& cl = (*clusters)[0];
  ASSERT_EQ(cl.cells.size(), 96u);
  EXPECT_EQ(cl.points.size(), 96u);
  EXPECT_EQ(cl.cells.front(), (CellIndex{30, 40}));
  EXPECT_EQ(cl.cells.back(), (CellIndex{41, 47}));
  EXPECT_NEAR(cl.max_height, 1.5f, 1e-3);
  for (const ObjectPoint& p : cl.points) EXPECT_NEAR(p.height, 1.5f, 1e-3);
}

TEST(ClustersTest, ThreeBandCellsGiveUpToThreePoints) {
  const SiteGrid grid = Grid(20, 20);
  LayeredRaster dem(grid);
  Layer& mx = dem.Add(layers::kMax, 0.0f);
  Layer& mn = dem.Add(layers::kMin, 0.0f);
  Layer& me = dem.Add(layers::kMean, 0.0f);
  for (int r = 10; r < 14; ++r) {
    for (int c = 5; c < 8; ++c) {
      if (r % 2 == 0) {  // full row: max / min / mean differ
        mx.at(r, c) = 2.0f;
        me.at(r, c) = 1.5f;
        mn.at(r, c) = c == 5 ? 0.3f : 0.8f;  // 0.3 m is not an object point
      } else {                               // alternate row: one value in all three
        mx.at(r, c) = me.at(r, c) = mn.at(r, c) = 1.8f;
      }
    }
  }
  Layer hag = mx;  // ground is 0
  auto clusters = ExtractClusters(dem, hag);
  ASSERT_TRUE(clusters.ok()) << clusters.status();
  ASSERT_EQ(clusters->size(), 1u);
  const Cluster& cl = (*clusters)[0];
  EXPECT_EQ(cl.cells.size(), 12u);
  // Even rows (10, 12): 2 cells x 3 points + 1 cell x 2 points; odd rows: 3 x 1.
  EXPECT_EQ(cl.points.size(), 2u * (2 * 3 + 2) + 2u * 3);
  EXPECT_EQ(cl.points[0].cell, (CellIndex{10, 5}));
  EXPECT_FLOAT_EQ(cl.points[0].height, 2.0f);
  EXPECT_FLOAT_EQ(cl.points[1].height, 1.5f);
  EXPECT_EQ(cl.points[2].cell, (CellIndex{10, 6}));
}

TEST(ClustersTest, EightConnectivityAndOrder) {
  const SiteGrid grid = Grid(10, 10);
  LayeredRaster dem(grid);
  Layer& e = dem.Add(layers::kElevation, 0.0f);
  e.at(2, 2) = 1.0f;
  e.at(3, 3) = 1.0f;  // diagonal: same cluster
  e.at(1, 7) = 0.6f;  // separate, first cell comes before (2, 2) in row-major order
  e.at(8, 8) = 0.5f;  // not above 0.5 m
  Layer hag = e;
  auto clusters = ExtractClusters(dem, hag);
  ASSERT_TRUE(clusters.ok());
  ASSERT_EQ(clusters->size(), 2u);
  EXPECT_EQ((*clusters)[0].cells, (std::vector<CellIndex>{{1, 7}}));
  EXPECT_EQ((*clusters)[1].cells, (std::vector<CellIndex>{{2, 2}, {3, 3}}));
  ClusterParams p;
  p.min_cluster_cells = 2;
  clusters = ExtractClusters(dem, hag, p);
  ASSERT_TRUE(clusters.ok());
  EXPECT_EQ(clusters->size(), 1u);
}

TEST(ClustersTest, UShapeJoinsAcrossRows) {
  // A U whose arms only meet at the bottom row: one cluster (union across runs).
  const SiteGrid grid = Grid(12, 12);
  LayeredRaster dem(grid);
  Layer& e = dem.Add(layers::kElevation, 0.0f);
  for (int r = 2; r < 10; ++r) e.at(r, 2) = e.at(r, 9) = 1.0f;
  for (int c = 2; c <= 9; ++c) e.at(9, c) = 1.0f;
  Layer hag = e;
  auto clusters = ExtractClusters(dem, hag);
  ASSERT_TRUE(clusters.ok());
  ASSERT_EQ(clusters->size(), 1u);
  EXPECT_EQ((*clusters)[0].cells.size(), 8u * 2 + 6u);
}

TEST(ClustersTest, BridgesSingleValueRowsForThinObjects) {
  // A north-south fence one cell wide: full rows see its max, single-value rows only a
  // mean below 0.5 m.
  const SiteGrid grid = Grid(20, 10);
  LayeredRaster dem(grid);
  Layer& mx = dem.Add(layers::kMax, 0.0f);
  Layer& mn = dem.Add(layers::kMin, 0.0f);
  Layer& me = dem.Add(layers::kMean, 0.0f);
  for (int r = 0; r < 20; ++r) {
    mn.at(r, 0) = -0.01f;  // every even row is a full row somewhere
    if (r % 2 == 1) mn.at(r, 0) = 0.0f;
  }
  for (int r = 2; r < 18; ++r) {
    if (r % 2 == 0) {
      mx.at(r, 4) = 1.9f;
      me.at(r, 4) = 0.4f;
    } else {
      mx.at(r, 4) = mn.at(r, 4) = me.at(r, 4) = 0.4f;
    }
  }
  Layer hag = mx;
  auto plain = ExtractClusters(dem, hag);
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->size(), 8u);
  ClusterParams p;
  p.bridge_single_value_rows = true;
  auto bridged = ExtractClusters(dem, hag, p);
  ASSERT_TRUE(bridged.ok());
  ASSERT_EQ(bridged->size(), 1u);
  EXPECT_EQ((*bridged)[0].cells.size(), 8u);
}

TEST(ClustersTest, BadInputs) {
  ClusterParams p;
  p.min_height_m = -1;
  EXPECT_FALSE(p.Validate().ok());
  LayeredRaster dem(Grid(4, 4));
  dem.Add(layers::kElevation, 0.0f);
  Layer wrong(3, 3, 0.0f);
  EXPECT_EQ(ExtractClusters(dem, wrong).status().code(), absl::StatusCode::kInvalidArgument);
  CancelToken cancel;
  cancel.Cancel();
  Layer hag(4, 4, 1.0f);
  EXPECT_EQ(ExtractClusters(dem, hag, ClusterParams(), cancel).status().code(),
            absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace digmap::segment
