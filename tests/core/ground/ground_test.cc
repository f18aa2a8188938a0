// Known-answer tests of the ground chain: region growing, consistency, holes, HAG.
#include "core/ground/ground.h"

#include <cmath>
#include <vector>

#include "core/ground/dem_layers.h"
#include "gtest/gtest.h"

namespace digmap::ground {
namespace {

constexpr double kCell = 0.25;

// z = ax * x + ay * y with x east, y north in metres from the lower-left corner.
float Plane(int rows, int r, int c, double ax, double ay) {
  const double x = (c + 0.5) * kCell, y = (rows - r - 0.5) * kCell;
  return static_cast<float>(ax * x + ay * y);
}

Layer TiltedPlane(int rows, int cols, double ax, double ay) {
  Layer l(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) l.at(r, c) = Plane(rows, r, c, ax, ay);
  return l;
}

TEST(GroundTest, ParamsValidate) {
  EXPECT_TRUE(GroundParams().Validate().ok());
  GroundParams p;
  p.max_inclination_deg = 95;
  EXPECT_EQ(p.Validate().code(), absl::StatusCode::kInvalidArgument);
  p = GroundParams();
  p.ring_width = 0;
  EXPECT_FALSE(p.Validate().ok());
  p = GroundParams();
  p.min_fit_cells = 2;
  EXPECT_FALSE(p.Validate().ok());
}

TEST(GroundTest, InclinationOfKnownPlane) {
  const double slope = std::tan(20.0 * 3.14159265358979 / 180.0);
  const Layer s = TiltedPlane(12, 12, slope * 0.6, slope * 0.8);
  auto incl = ComputeInclination(s, kCell, GroundParams());
  ASSERT_TRUE(incl.ok());
  for (int r = 0; r < 12; ++r)
    for (int c = 0; c < 12; ++c) EXPECT_NEAR(incl->at(r, c), 20.0, 1e-3);
}

TEST(GroundTest, SteepPlaneIsNotGround) {
  const double slope = std::tan(35.0 * 3.14159265358979 / 180.0);
  const Layer s = TiltedPlane(20, 20, slope, 0.0);
  GroundWorkspace ws;
  Layer g;
  auto n = ExtractDayGround(s, kCell, GroundParams(), ws, g);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 0);
  EXPECT_EQ(g.CountValid(), 0);
}

TEST(GroundTest, TiltedPlaneWithBoxGivesExactGround) {
  const int rows = 80, cols = 100;
  const double ax = 0.25, ay = -0.15;  // ~16 deg
  Layer s = TiltedPlane(rows, cols, ax, ay);
  const int br0 = 30, br1 = 42, bc0 = 40, bc1 = 48;  // 12 x 8 cells box, 1.5 m high
  for (int r = br0; r < br1; ++r)
    for (int c = bc0; c < bc1; ++c) s.at(r, c) += 1.5f;
  GroundParams params;
  GroundWorkspace ws;
  Layer day;
  auto n = ExtractDayGround(s, kCell, params, ws, day);
  ASSERT_TRUE(n.ok()) << n.status();
  // Ground = everything but the box and the one-cell band whose window touches it.
  EXPECT_EQ(*n, rows * cols - (br1 - br0 + 2) * (bc1 - bc0 + 2));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const bool near_box = r >= br0 - 1 && r <= br1 && c >= bc0 - 1 && c <= bc1;
      EXPECT_EQ(std::isnan(day.at(r, c)), near_box) << r << "," << c;
    }
  }
  Layer fused;
  const Layer* days[] = {&day};
  ASSERT_TRUE(FuseGrounds(days, fused).ok());
  auto holes = FillGroundHoles(fused, kCell, params, ws);
  ASSERT_TRUE(holes.ok()) << holes.status();
  EXPECT_EQ(holes->holes, 1);
  EXPECT_EQ(holes->unfilled_cells, 0);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) ASSERT_NEAR(fused.at(r, c), Plane(rows, r, c, ax, ay), 1e-3);
  Layer hag;
  ASSERT_TRUE(ComputeHeightAboveGround(s, day, fused, hag).ok());
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const bool in_box = r >= br0 && r < br1 && c >= bc0 && c < bc1;
      ASSERT_NEAR(hag.at(r, c), in_box ? 1.5f : 0.0f, 1e-3) << r << "," << c;
    }
  }
}

TEST(GroundTest, FillsEnclosedHoleWithPlane) {
  const int rows = 60, cols = 60;
  const double ax = 0.1, ay = 0.3;
  const Layer truth = TiltedPlane(rows, cols, ax, ay);
  Layer g = truth;
  int hole_cells = 0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      if ((r - 30) * (r - 30) + (c - 25) * (c - 25) <= 64) {
        g.at(r, c) = kMissing;
        ++hole_cells;
      }
    }
  }
  // An open gap on the west border too.
  for (int r = 5; r < 10; ++r)
    for (int c = 0; c < 3; ++c) g.at(r, c) = kMissing;
  GroundWorkspace ws;
  auto st = FillGroundHoles(g, kCell, GroundParams(), ws);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->holes, 1);
  EXPECT_EQ(st->hole_cells, hole_cells);
  EXPECT_EQ(st->open_gap_cells, 15);
  EXPECT_EQ(st->unfilled_cells, 0);
  for (int r = 20; r <= 40; ++r)
    for (int c = 15; c <= 35; ++c) ASSERT_NEAR(g.at(r, c), truth.at(r, c), 1e-4);
  // The nearest fill of the open gap stays near the plane (0.3 m/m slope, <= 3 cells deep).
  for (int r = 5; r < 10; ++r)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(g.at(r, c), truth.at(r, c), 0.25);
}

TEST(GroundTest, OpenGapFillNoneLeavesGap) {
  Layer g(10, 10, 1.0f);
  g.at(0, 0) = kMissing;
  GroundParams p;
  p.open_gap_fill = OpenGapFill::kNone;
  GroundWorkspace ws;
  auto st = FillGroundHoles(g, kCell, p, ws);
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->unfilled_cells, 1);
  Layer empty(4, 4);
  EXPECT_EQ(FillGroundHoles(empty, kCell, p, ws).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

// A cone pile of `height` at (r0, c0) with `radius` cells, added to a flat surface.
void AddPile(Layer& s, int r0, int c0, double radius, double height) {
  for (int r = 0; r < s.rows(); ++r) {
    for (int c = 0; c < s.cols(); ++c) {
      const double d = std::hypot(r - r0, c - c0);
      if (d < radius) s.at(r, c) += static_cast<float>(height * (1.0 - d / radius));
    }
  }
}

TEST(GroundTest, ConsistencyRemovesOneDayPile) {
  const int rows = 60, cols = 60;
  std::vector<Layer> surfaces(3, Layer(rows, cols, 0.0f));
  // Deterministic small noise so sigma is not degenerate.
  for (int d = 0; d < 3; ++d)
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        surfaces[d].at(r, c) = 0.01f * static_cast<float>(((r * 7 + c * 13 + d * 5) % 5) - 2);
  // Gentle pile (0.8 m over 16 cells = 4 m: ~11 deg) on day 1 only.
  AddPile(surfaces[1], 30, 30, 16.0, 0.8);
  GroundParams params;
  GroundWorkspace ws;
  std::vector<Layer> grounds(3);
  for (int d = 0; d < 3; ++d)
    ASSERT_TRUE(ExtractDayGround(surfaces[d], kCell, params, ws, grounds[d]).ok());
  // Region growing alone takes the pile as ground.
  EXPECT_FALSE(std::isnan(grounds[1].at(30, 30)));
  Layer* ptrs[] = {&grounds[0], &grounds[1], &grounds[2]};
  auto stats = ApplyMultiDayConsistency(ptrs, params, ws);
  ASSERT_TRUE(stats.ok()) << stats.status();
  EXPECT_GT(stats->sigma_m, 0.0);
  EXPECT_LT(stats->sigma_m, 0.03);
  EXPECT_EQ(stats->dropped_per_day[0], 0);
  EXPECT_EQ(stats->dropped_per_day[2], 0);
  EXPECT_GT(stats->dropped_per_day[1], 300);
  EXPECT_TRUE(std::isnan(grounds[1].at(30, 30)));
  Layer fused;
  const Layer* cptrs[] = {&grounds[0], &grounds[1], &grounds[2]};
  ASSERT_TRUE(FuseGrounds(cptrs, fused).ok());
  ASSERT_TRUE(FillGroundHoles(fused, kCell, params, ws).ok());
  Layer hag;
  ASSERT_TRUE(ComputeHeightAboveGround(surfaces[1], grounds[1], fused, hag).ok());
  EXPECT_NEAR(hag.at(30, 30), 0.8, 0.03);
  EXPECT_NEAR(fused.at(30, 30), 0.0, 0.03);
}

TEST(GroundTest, TwoDayConsistencyDropsBothDaysAtPileAndPlaneFillsIt) {
  const int rows = 60, cols = 60;
  std::vector<Layer> surfaces(2, Layer(rows, cols, 0.0f));
  for (int d = 0; d < 2; ++d)
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        surfaces[d].at(r, c) = 0.01f * static_cast<float>(((r * 7 + c * 13 + d * 5) % 5) - 2);
  AddPile(surfaces[1], 30, 30, 16.0, 0.8);
  GroundParams params;
  GroundWorkspace ws;
  std::vector<Layer> grounds(2);
  for (int d = 0; d < 2; ++d)
    ASSERT_TRUE(ExtractDayGround(surfaces[d], kCell, params, ws, grounds[d]).ok());
  Layer* ptrs[] = {&grounds[0], &grounds[1]};
  auto stats = ApplyMultiDayConsistency(ptrs, params, ws);
  ASSERT_TRUE(stats.ok());
  // The median of two days is their mean: both days lose the pile's cells.
  EXPECT_EQ(stats->dropped_per_day[0], stats->dropped_per_day[1]);
  EXPECT_TRUE(std::isnan(grounds[0].at(30, 30)));
  EXPECT_TRUE(std::isnan(grounds[1].at(30, 30)));
  Layer fused;
  const Layer* cptrs[] = {&grounds[0], &grounds[1]};
  ASSERT_TRUE(FuseGrounds(cptrs, fused).ok());
  ASSERT_TRUE(FillGroundHoles(fused, kCell, params, ws).ok());
  // The pile's foot (within 3 sigma of the two-day mean) stays ground and lifts the ring
  // plane by a few centimetres.
  EXPECT_NEAR(fused.at(30, 30), 0.0, 0.06);
  Layer hag;
  ASSERT_TRUE(ComputeHeightAboveGround(surfaces[1], grounds[1], fused, hag).ok());
  EXPECT_NEAR(hag.at(30, 30), 0.8, 0.06);
}

TEST(GroundTest, UnmeasuredCellsDoNotOpenAHole) {
  // A hole next to a no-return band (a LiDAR shadow) that runs to the grid border: with the
  // measured surfaces given, the hole is still enclosed and plane-filled.
  const int rows = 40, cols = 40;
  const double ax = 0.2, ay = 0.1;
  const Layer truth = TiltedPlane(rows, cols, ax, ay);
  Layer surface = truth;
  Layer g = truth;
  for (int r = 15; r < 25; ++r)
    for (int c = 15; c < 25; ++c) g.at(r, c) = kMissing;  // object: measured, no ground
  for (int c = 25; c < cols; ++c) {
    for (int r = 18; r < 21; ++r) {
      surface.at(r, c) = kMissing;  // shadow to the east border: no return at all
      g.at(r, c) = kMissing;
    }
  }
  GroundWorkspace ws;
  Layer open = g;
  auto st_open = FillGroundHoles(open, kCell, GroundParams(), ws);
  ASSERT_TRUE(st_open.ok());
  EXPECT_EQ(st_open->holes, 0);  // without the measured layer it all touches the border
  const Layer* measured[] = {&surface};
  auto st = FillGroundHoles(g, kCell, GroundParams(), ws, measured);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->holes, 1);
  EXPECT_EQ(st->hole_cells, 100);
  EXPECT_EQ(st->unfilled_cells, 0);
  for (int r = 15; r < 25; ++r)
    for (int c = 15; c < 25; ++c) ASSERT_NEAR(g.at(r, c), truth.at(r, c), 1e-4);
}

TEST(GroundTest, WorkspaceReusesBuffers) {
  const Layer s = TiltedPlane(64, 64, 0.1, 0.1);
  GroundWorkspace ws;
  Layer g;
  ASSERT_TRUE(ExtractDayGround(s, kCell, GroundParams(), ws, g).ok());
  const auto* parent = ws.parent.data();
  const float* gd = g.data();
  const std::size_t held = ws.BytesHeld();
  ASSERT_TRUE(ExtractDayGround(s, kCell, GroundParams(), ws, g).ok());
  EXPECT_EQ(ws.parent.data(), parent);
  EXPECT_EQ(g.data(), gd);
  EXPECT_EQ(ws.BytesHeld(), held);
}

TEST(GroundTest, EstimateGroundOnRasters) {
  SiteGrid grid;
  grid.rows = 40;
  grid.cols = 50;
  LayeredRaster dem(grid);
  Layer& e = dem.Add(layers::kElevation, 2.0f);
  for (int r = 10; r < 20; ++r)
    for (int c = 10; c < 20; ++c) e.at(r, c) = 3.0f;
  const LayeredRaster* days[] = {&dem};
  auto res = EstimateGround(days, GroundParams());
  ASSERT_TRUE(res.ok()) << res.status();
  ASSERT_EQ(res->height_above_ground.size(), 1u);
  EXPECT_NEAR(res->height_above_ground[0].at(15, 15), 1.0f, 1e-5);
  EXPECT_NEAR(res->height_above_ground[0].at(0, 0), 0.0f, 1e-5);
  EXPECT_EQ(res->fused.CountValid(), grid.num_cells());
  LayeredRaster bad(grid);
  bad.Add("foo");
  const LayeredRaster* bad_days[] = {&bad};
  EXPECT_EQ(EstimateGround(bad_days, GroundParams()).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace digmap::ground
