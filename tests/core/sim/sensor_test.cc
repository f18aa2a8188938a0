// The line-scanning LiDAR of the sensor families: density, range noise, occlusion, dropouts,
// artefacts, product formats, gap fill, family draws and overrides.
#include "core/sim/sensor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "core/sim/solids.h"

namespace digmap::sim::internal {
namespace {

// A flat site (ground at z0) with optional wall / box objects painted into the fine grid.
struct Scene {
  SiteGrid grid;
  Layer ground;
  std::vector<float> fine_top;
  std::vector<std::uint16_t> fine_own;
  std::vector<std::uint8_t> flags;
  std::vector<float> dropout;

  Scene(double w, double h, float z0 = 10.0f) {
    grid.cell_size = 0.25;
    grid.cols = static_cast<int>(w / 0.25);
    grid.rows = static_cast<int>(h / 0.25);
    ground = Layer(grid.rows, grid.cols, z0);
    fine_top.assign(4 * static_cast<std::size_t>(grid.num_cells()), kNoTop);
    fine_own.assign(fine_top.size(), 0);
    flags.assign(static_cast<std::size_t>(grid.num_cells()), 0);
  }
  // An axis-aligned box [x0, x1] x [y0, y1] (local metres) of absolute top z.
  void AddBox(double x0, double x1, double y0, double y1, float z, float drop = 0.0f) {
    dropout.push_back(drop);
    const int fcols = 2 * grid.cols, frows = 2 * grid.rows;
    for (int i = 0; i < frows; ++i)
      for (int j = 0; j < fcols; ++j) {
        const double x = (j + 0.5) * 0.125, y = grid.rows * 0.25 - (i + 0.5) * 0.125;
        if (x < x0 || x > x1 || y < y0 || y > y1) continue;
        fine_top[static_cast<std::size_t>(i) * fcols + j] = z;
        fine_own[static_cast<std::size_t>(i) * fcols + j] =
            static_cast<std::uint16_t>(dropout.size());
      }
  }
  LidarInput Input() const {
    LidarInput in;
    in.grid = &grid;
    in.ground = &ground;
    in.fine_top = fine_top.data();
    in.fine_own = fine_own.data();
    in.flags = flags.data();
    in.dropout = dropout;
    return in;
  }
};

LidarParams Quiet() {
  LidarParams p;
  p.heading = 0.0;
  p.altitude = 60.0;
  p.half_angle = 0.6;
  p.side_overlap = 0.3;
  p.density = 50.0;
  p.roll_amp = p.pitch_amp = p.yaw_amp = 0.0;
  p.alt_amp = p.drift_amp = 0.0;
  p.range_sigma = 0.0;
  p.strip_bias = 0.0;
  p.divergence = 0.0;
  p.pulse_loss = 0.0;
  p.multipath_rate = p.flying_rate = 0.0;
  p.odd_rows = SimConfig::OddRows::kNone;
  p.seed = 3;
  return p;
}

struct Scan {
  Layer max, min, mean;
  LidarOutput out;
  std::vector<std::array<float, 3>> points;
  Scan(const Scene& scene, const LidarParams& p) {
    out.max = &max, out.min = &min, out.mean = &mean, out.points = &points;
    RunLidar(p, scene.Input(), &out);
  }
};

TEST(LidarTest, ReturnsPerSquareMetreMatchTheDensityOnFlatGround) {
  const Scene scene(120, 90);
  for (double density : {20.0, 100.0, 300.0}) {
    LidarParams p = Quiet();
    p.density = density;
    const Scan run(scene, p);
    // Interior (5 m from the border).
    std::int64_t inside = 0;
    for (const auto& q : run.points) inside += q[0] > 5 && q[0] < 115 && q[1] > 5 && q[1] < 85;
    const double measured = inside / (110.0 * 80.0);
    EXPECT_NEAR(measured, density, 0.1 * density) << density;
  }
  // Pulse loss removes its share; density varies locally (strip overlaps, scan angle).
  LidarParams p = Quiet();
  p.density = 100.0;
  p.pulse_loss = 0.2;
  const Scan run(scene, p);
  EXPECT_NEAR(static_cast<double>(run.out.returns) / run.out.pulses, 0.8, 0.01);
  std::vector<double> block(24 * 18, 0.0);
  for (const auto& q : run.points) {
    const int bx = static_cast<int>(q[0] / 5.0), by = static_cast<int>(q[1] / 5.0);
    if (bx >= 0 && bx < 24 && by >= 0 && by < 18) block[by * 24 + bx] += 1.0;
  }
  const double mean = std::accumulate(block.begin(), block.end(), 0.0) / block.size();
  double var = 0.0;
  for (double b : block) var += (b - mean) * (b - mean);
  EXPECT_GT(std::sqrt(var / block.size()) / mean, 0.05);
}

TEST(LidarTest, RangeNoiseSigmaIsRecoveredFromAFlatPlane) {
  const Scene scene(100, 80, 10.0f);
  for (double sigma : {0.01, 0.03, 0.05}) {
    LidarParams p = Quiet();
    p.range_sigma = sigma;
    const Scan run(scene, p);
    double s = 0.0, s2 = 0.0;
    for (const auto& q : run.points) s += q[2] - 10.0, s2 += (q[2] - 10.0) * (q[2] - 10.0);
    const double n = static_cast<double>(run.points.size());
    const double sd = std::sqrt(s2 / n - (s / n) * (s / n));
    // Along the ray: the vertical part is sigma cos(theta), |theta| <= 0.6 rad.
    const double cos_rms = std::sqrt(0.5 + std::sin(1.2) / (4 * 0.6));
    EXPECT_NEAR(sd / cos_rms, sigma, 0.1 * sigma) << sigma;
    EXPECT_NEAR(s / n, 0.0, 0.002);
  }
}

TEST(LidarTest, NoReturnsInTheShadowBehindATallWallForAnObliqueStrip) {
  Scene scene(100, 100, 0.0f);
  scene.AddBox(50.0, 51.0, 20.0, 80.0, 6.0f);  // 6 m wall running north-south
  LidarParams p = Quiet();
  p.heading = 3.14159265358979 / 2;  // flying north; across-track axis is +x
  p.half_angle = 0.7;
  p.side_overlap = -5.0;  // strips 600 m apart: a single strip at x = 22 m
  const double spacing = 2.0 * 60.0 * std::tan(0.7) * 6.0;
  p.strip_offset = 1.0 - (spacing - 22.0) / spacing;
  p.density = 100.0;
  const Scan run(scene, p);
  auto returns_in = [&](double x0, double x1) {
    int n = 0;
    for (const auto& q : run.points) n += q[0] > x0 && q[0] < x1 && q[1] > 30 && q[1] < 70;
    return n;
  };
  // The strip is west of the wall: rays reach the wall's far side at ~26 deg, so 6 m of wall
  // hide ~2.9 m of ground east of it.
  EXPECT_EQ(returns_in(51.3, 53.6), 0);
  EXPECT_GT(returns_in(46.0, 49.5), 1000);  // the near side is seen
  EXPECT_GT(returns_in(55.0, 58.0), 1000);  // beyond the shadow
  EXPECT_GT(returns_in(50.1, 50.9), 100);   // the wall's top
  // Those hidden cells have no value in the DEM.
  for (int r = 0; r < scene.grid.rows; ++r) {
    const double y = (scene.grid.rows - r - 0.5) * 0.25;
    if (y < 32 || y > 68) continue;
    for (int c = static_cast<int>(51.5 / 0.25); c < static_cast<int>(53.4 / 0.25); ++c)
      EXPECT_TRUE(std::isnan(run.mean.at(r, c))) << r << "," << c;
  }
}

TEST(LidarTest, DarkObjectsAndWaterLoseReturns) {
  Scene scene(100, 80, 0.0f);
  scene.AddBox(30, 34, 30, 32, 1.5f, 0.0f);  // bright car
  scene.AddBox(60, 64, 30, 32, 1.5f, 0.8f);  // dark car: 80 % lost
  for (int r = 0; r < scene.grid.rows; ++r)
    for (int c = 0; c < scene.grid.cols; ++c) {
      const double x = (c + 0.5) * 0.25, y = (scene.grid.rows - r - 0.5) * 0.25;
      if (std::hypot(x - 50, y - 60) < 3.0) scene.flags[r * scene.grid.cols + c] |= kFlagPuddle;
    }
  LidarParams p = Quiet();
  p.density = 200.0;
  const Scan run(scene, p);
  auto count = [&](double x0, double x1, double y0, double y1, float zmin) {
    int n = 0;
    for (const auto& q : run.points)
      n += q[0] > x0 && q[0] < x1 && q[1] > y0 && q[1] < y1 && q[2] > zmin;
    return n;
  };
  const int bright = count(30.2, 33.8, 30.2, 31.8, 1.0f),
            dark = count(60.2, 63.8, 30.2, 31.8, 1.0f);
  EXPECT_GT(bright, 500);
  EXPECT_NEAR(static_cast<double>(dark) / bright, 0.2, 0.06);
  const int water = count(48, 52, 58, 62, -1.0f), dry = count(18, 22, 58, 62, -1.0f);
  EXPECT_LT(water, dry / 10);
}

TEST(LidarTest, ArtefactsRaiseSingleCellsAboveTheGround) {
  const Scene scene(100, 80, 5.0f);
  LidarParams p = Quiet();
  p.multipath_rate = 2e-4;
  p.flying_rate = 4e-4;
  p.odd_rows = SimConfig::OddRows::kMean;
  const Scan run(scene, p);
  ASSERT_GT(run.out.artefacts.size(), 20u);
  int multipath = 0;
  for (const LidarArtefact& a : run.out.artefacts) {
    EXPECT_GT(a.height, 0.5f);
    EXPECT_LT(a.height, 60.5f);
    multipath += a.multipath ? 1 : 0;
  }
  EXPECT_GT(multipath, 0);
}

TEST(LidarTest, AlternateRowFormatsOneBandAndGapFill) {
  Scene scene(80, 60, 2.0f);
  scene.AddBox(20, 26, 20, 23, 5.0f);
  for (SimConfig::OddRows mode :
       {SimConfig::OddRows::kMean, SimConfig::OddRows::kNearest, SimConfig::OddRows::kNone}) {
    LidarParams p = Quiet();
    p.range_sigma = 0.03;
    p.odd_rows = mode;
    const Scan run(scene, p);
    std::int64_t odd_distinct = 0, even = 0, even_distinct = 0;
    for (int r = 0; r < scene.grid.rows; ++r)
      for (int c = 0; c < scene.grid.cols; ++c) {
        const float a = run.max.at(r, c), b = run.min.at(r, c), m = run.mean.at(r, c);
        ASSERT_EQ(std::isnan(a), std::isnan(m));
        ASSERT_EQ(std::isnan(b), std::isnan(m));
        if (std::isnan(a)) continue;
        ASSERT_GE(a, m);
        ASSERT_GE(m, b);
        if (r % 2 == 1) {
          odd_distinct += a > b ? 1 : 0;
          if (mode != SimConfig::OddRows::kNone) {
            ASSERT_TRUE(a == b && b == m) << r << "," << c;
          }
        } else {
          ++even;
          even_distinct += a > b ? 1 : 0;
        }
      }
    EXPECT_GT(even_distinct, even * 8 / 10);
    if (mode == SimConfig::OddRows::kNone) {
      EXPECT_GT(odd_distinct, 0);
    }
  }
  // One band: the max of the returns is never below their mean.
  LidarParams p = Quiet();
  p.range_sigma = 0.03;
  p.one_band = true;
  const Scan mean_run(scene, p);
  p.one_band_max = true;
  const Scan max_run(scene, p);
  std::int64_t higher = 0;
  for (std::int64_t i = 0; i < scene.grid.num_cells(); ++i) {
    const float a = max_run.mean.data()[i], b = mean_run.mean.data()[i];
    ASSERT_EQ(std::isnan(a), std::isnan(b));
    if (std::isnan(a)) continue;
    ASSERT_GE(a, b);
    higher += a > b ? 1 : 0;
  }
  EXPECT_GT(higher, scene.grid.num_cells() / 2);
  // Gap fill: a sparse product without holes; observed cells unchanged, filled ones between
  // their neighbours.
  p = Quiet();
  p.density = 8.0;
  p.odd_rows = SimConfig::OddRows::kMean;
  const Scan sparse(scene, p);
  p.gap_fill = true;
  const Scan filled(scene, p);
  std::int64_t holes = 0, holes_after = 0;
  for (int r = 0; r < scene.grid.rows; ++r)
    for (int c = 0; c < scene.grid.cols; ++c) {
      const float before = sparse.mean.at(r, c), after = filled.mean.at(r, c);
      holes += std::isnan(before) ? 1 : 0;
      holes_after += std::isnan(after) ? 1 : 0;
      if (!std::isnan(before)) {
        ASSERT_EQ(before, after);
      } else if (!std::isnan(after)) {
        EXPECT_GE(after, 1.9f);
        EXPECT_LE(after, 5.1f);
        if (r % 2 == 1) {
          ASSERT_TRUE(filled.max.at(r, c) == after && filled.min.at(r, c) == after);
        }
        ASSERT_GE(filled.max.at(r, c), after);
        ASSERT_LE(filled.min.at(r, c), after);
      }
    }
  EXPECT_GT(holes, scene.grid.num_cells() / 10);
  EXPECT_EQ(holes_after, 0);
}

TEST(LidarTest, FamiliesDrawWideRangesAndOverridesWin) {
  LayoutData lay;
  lay.width = 200, lay.height = 150;
  double dmin = 1e9, dmax = 0, amin = 1e9, amax = 0;
  int one_band = 0, gap = 0, n = 0;
  for (int f = 1; f <= 3; ++f) {
    for (std::uint64_t seed = 1; seed <= 60; ++seed) {
      SimConfig c;
      c.sensor_family = f;
      c.seed = seed;
      const LidarParams p = DrawLidarParams(c, lay, static_cast<int>(seed % 5));
      EXPECT_GE(p.density, 15.0);
      EXPECT_LE(p.density, 400.0);
      EXPECT_GE(p.altitude, 40.0);
      EXPECT_LE(p.altitude, 120.0);
      EXPECT_GE(p.half_angle, 0.52);
      EXPECT_LE(p.half_angle, 0.70);
      EXPECT_GE(p.side_overlap, 0.2);
      EXPECT_LE(p.side_overlap, 0.5);
      EXPECT_GE(p.range_sigma, 0.01);
      EXPECT_LE(p.range_sigma, 0.05);
      dmin = std::min(dmin, p.density), dmax = std::max(dmax, p.density);
      amin = std::min(amin, p.altitude), amax = std::max(amax, p.altitude);
      one_band += p.one_band, gap += p.gap_fill, ++n;
    }
  }
  EXPECT_LT(dmin, 25.0);
  EXPECT_GT(dmax, 300.0);
  EXPECT_LT(amin, 50.0);
  EXPECT_GT(amax, 105.0);
  EXPECT_GT(one_band, n / 10);
  EXPECT_LT(one_band, n * 9 / 10);
  EXPECT_GT(gap, n / 10);
  SimConfig c;
  c.sensor_family = 2;
  c.density_pts_m2 = 123.0;
  c.range_noise_m = 0.011;
  c.one_band = false;
  c.odd_rows = SimConfig::OddRows::kNearest;
  c.gap_fill = false;
  for (int day = 0; day < 5; ++day) {
    const LidarParams p = DrawLidarParams(c, lay, day);
    EXPECT_EQ(p.density, 123.0);
    EXPECT_EQ(p.range_sigma, 0.011);
    EXPECT_FALSE(p.one_band);
    EXPECT_EQ(p.odd_rows, SimConfig::OddRows::kNearest);
    EXPECT_FALSE(p.gap_fill);
  }
}

}  // namespace
}  // namespace digmap::sim::internal
