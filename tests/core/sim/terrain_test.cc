// Terrain families: pits deepening at their drawn rate with banks in range, fills rising,
// regraded strips, backfill after the change day, and ground that changes only where scheduled.
#include "core/sim/terrain.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/sim/layout.h"
#include "core/sim/site_simulator.h"

namespace digmap::sim::internal {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Planned {
  SimConfig cfg;
  SiteGrid grid;
  LayoutData lay;
  Layer terrain;
  TerrainPlan plan;
};

Planned Plan(int family, std::uint64_t seed, int days = 6) {
  Planned p;
  p.cfg = SimConfig::Default();
  p.cfg.seed = seed;
  p.cfg.num_days = days;
  p.cfg.terrain_family = family;
  p.grid.cell_size = 0.25;
  p.grid.rows = 600;
  p.grid.cols = 800;
  BuildClassicLayout(p.cfg, p.grid, &p.lay);
  p.plan = PlanFamilyTerrain(p.cfg, p.grid, p.lay, &p.terrain);
  return p;
}

// A floor point of pit p far from its ramp; *ramp_limit: the depth the ramp allows there.
void FloorPoint(const TerrainPlan::Pit& p, double* x, double* y, double* ramp_limit = nullptr) {
  const double u = p.ramp_side == 0 ? -0.25 * p.f.hl : p.ramp_side == 1 ? 0.25 * p.f.hl : 0.0;
  const double v = p.ramp_side == 2 ? -0.25 * p.f.hw : p.ramp_side == 3 ? 0.25 * p.f.hw : 0.0;
  *x = p.f.cx + u * std::cos(p.f.yaw) - v * std::sin(p.f.yaw);
  *y = p.f.cy + u * std::sin(p.f.yaw) + v * std::cos(p.f.yaw);
  // The deepest the ramp and the banks let the floor be there.
  const double inside = std::min(p.f.hl - std::abs(u), p.f.hw - std::abs(v));
  if (ramp_limit != nullptr)
    *ramp_limit =
        std::min(1.25 * (p.ramp_side < 2 ? p.f.hl : p.f.hw) * p.ramp_grade, inside * p.tan_bank);
}

TEST(TerrainFamilyTest, PitsDeepenByTheirRateWithBanksInRange) {
  double max_bank = 0.0, min_rate = 1.0, max_rate = 0.0;
  for (int f = 1; f <= 3; ++f) {
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
      const Planned p = Plan(f, seed);
      ASSERT_FALSE(p.plan.pits.empty());
      for (const TerrainPlan::Pit& pit : p.plan.pits) {
        const double bank = std::atan(pit.tan_bank) / kDeg;
        EXPECT_GE(bank, 20.0 - 1e-9);
        EXPECT_LE(bank, 32.0 + 1e-9);
        max_bank = std::max(max_bank, bank);
        EXPECT_GE(pit.rate, 0.05);
        EXPECT_LE(pit.rate, 0.35);
        min_rate = std::min(min_rate, pit.rate), max_rate = std::max(max_rate, pit.rate);
        double x, y, ramp_limit;
        FloorPoint(pit, &x, &y, &ramp_limit);
        for (int d = pit.first_day; d + 1 <= std::min(pit.last_day, p.cfg.num_days - 1); ++d) {
          const double a = EarthworkDelta(p.plan, d, x, y), b = EarthworkDelta(p.plan, d + 1, x, y);
          // Until it reaches its final depth (or the depth its ramp reaches).
          if (-b >= std::min(pit.max_depth, ramp_limit) - 1e-9) break;
          EXPECT_NEAR(a - b, pit.rate, 1e-9) << "family " << f << " day " << d;
        }
        // The bank's slope, halfway between rim and floor on the side opposite the ramp.
        const int d = std::min(pit.last_day, p.cfg.num_days - 1);
        const double depth = -EarthworkDelta(p.plan, d, x, y);
        const double run = depth / pit.tan_bank;
        const double sign = pit.ramp_side == 1 ? 1.0 : -1.0;  // a u side without the ramp
        const double u1 = sign * (pit.f.hl - 0.4 * run), u2 = sign * (pit.f.hl - 0.6 * run);
        auto at = [&](double u) {
          return EarthworkDelta(p.plan, d, pit.f.cx + u * std::cos(pit.f.yaw),
                                pit.f.cy + u * std::sin(pit.f.yaw));
        };
        if (run > 1.0 && pit.ramp_side != (sign > 0 ? 0 : 1)) {
          EXPECT_NEAR((at(u1) - at(u2)) / (0.2 * run), pit.tan_bank, 1e-6);
        }
      }
    }
  }
  EXPECT_GT(max_bank, 29.0);  // some steep banks near 30 deg
  EXPECT_LT(min_rate, 0.1);
  EXPECT_GT(max_rate, 0.25);
}

TEST(TerrainFamilyTest, FillsRiseAndStripsAreGradedToAPlane) {
  for (int f = 1; f <= 3; ++f) {
    const Planned p = Plan(f, 3);
    ASSERT_FALSE(p.plan.fills.empty());
    for (const TerrainPlan::Fill& fill : p.plan.fills) {
      EXPECT_GE(fill.rate, 0.05);
      EXPECT_LE(fill.rate, 0.30);
      const double side = std::atan(fill.tan_side) / kDeg;
      EXPECT_GE(side, 18.0 - 1e-9);
      EXPECT_LE(side, 30.0 + 1e-9);
      for (int d = 0; d + 1 < p.cfg.num_days; ++d) {
        const double a = EarthworkDelta(p.plan, d, fill.f.cx, fill.f.cy);
        const double b = EarthworkDelta(p.plan, d + 1, fill.f.cx, fill.f.cy);
        if (b >= fill.max_height - 1e-9) break;
        EXPECT_NEAR(b - a, fill.rate, 1e-9);
      }
    }
    ASSERT_FALSE(p.plan.strips.empty());
    const TerrainPlan::Strip& st = p.plan.strips[0];
    const int last = p.cfg.num_days - 1;
    const double front = std::min(st.front0 + st.speed * last, st.f.hl);
    ASSERT_GT(front + st.f.hl, 6.0);
    // Behind the front (3 m in from the edges) the ground is the design plane.
    for (double u = -st.f.hl + 0.5; u < front - 3.5; u += 2.0) {
      for (double v = -st.f.hw + 0.5; v <= st.f.hw - 0.5; v += 1.0) {
        const double x = st.f.cx + u * std::cos(st.f.yaw) - v * std::sin(st.f.yaw);
        const double y = st.f.cy + u * std::sin(st.f.yaw) + v * std::cos(st.f.yaw);
        const int r = static_cast<int>(p.grid.rows - y / 0.25), c = static_cast<int>(x / 0.25);
        const double z = p.plan.base.at(r, c) + EarthworkDelta(p.plan, last, x, y);
        EXPECT_NEAR(z, st.z0 + st.gu * u + st.gv * v, 1e-4);
      }
    }
  }
}

TEST(TerrainFamilyTest, AfterTheChangeDayAPitIsBackfilledAndANewOneStarted) {
  const Planned p = Plan(2, 7, 8);
  const int change = p.lay.change_day;
  ASSERT_GE(change, 0);
  ASSERT_GE(p.plan.pits.size(), 2u);
  const TerrainPlan::Pit& old_pit = p.plan.pits.front();
  const TerrainPlan::Pit& new_pit = p.plan.pits.back();
  EXPECT_EQ(old_pit.last_day, change);
  EXPECT_EQ(new_pit.first_day, change + 1);
  double x, y;
  FloorPoint(old_pit, &x, &y);
  EXPECT_LT(EarthworkDelta(p.plan, change, x, y), -0.5);
  EXPECT_LE(std::abs(EarthworkDelta(p.plan, change + 1, x, y)), 0.041);
  FloorPoint(new_pit, &x, &y);
  EXPECT_EQ(EarthworkDelta(p.plan, change, x, y), 0.0);
  EXPECT_LT(EarthworkDelta(p.plan, change + 1, x, y), 0.0);
  EXPECT_LT(EarthworkDelta(p.plan, change + 2, x, y), EarthworkDelta(p.plan, change + 1, x, y));
}

TEST(TerrainFamilyTest, GroundChangesOnlyWhereScheduledPlusMud) {
  for (int f = 1; f <= 3; ++f) {
    const Planned p = Plan(f, 4);
    Layer g1, g2;
    std::vector<std::uint8_t> flags(static_cast<std::size_t>(p.grid.num_cells()), 0);
    FillFamilyDayGround(p.cfg, p.grid, p.terrain, p.lay, p.plan, 1, &g1, flags.data());
    FillFamilyDayGround(p.cfg, p.grid, p.terrain, p.lay, p.plan, 2, &g2, flags.data());
    auto in_works = [&](double x, double y) {
      auto inside = [&](const AreaFrame& fr, double grow) {
        const double c = std::cos(fr.yaw), s = std::sin(fr.yaw);
        const double u = (x - fr.cx) * c + (y - fr.cy) * s, v = -(x - fr.cx) * s + (y - fr.cy) * c;
        return std::abs(u) <= fr.hl + grow && std::abs(v) <= fr.hw + grow;
      };
      for (const auto& pit : p.plan.pits)
        if (inside(pit.f, 0.5)) return true;
      for (const auto& fill : p.plan.fills)
        if (inside(fill.f, 0.5)) return true;
      for (const auto& st : p.plan.strips)
        if (inside(st.f, 3.5)) return true;
      return false;
    };
    std::int64_t changed_in_works = 0;
    double max_elsewhere = 0.0;
    for (int r = 0; r < p.grid.rows; r += 3) {
      for (int c = 0; c < p.grid.cols; c += 3) {
        const double x = (c + 0.5) * 0.25, y = (p.grid.rows - r - 0.5) * 0.25;
        const double d = g2.at(r, c) - g1.at(r, c);
        const std::size_t li = static_cast<std::size_t>(r) * p.grid.cols + c;
        if (in_works(x, y)) {
          changed_in_works += std::abs(d) > 0.04 ? 1 : 0;
        } else if (!(flags[li] & kFlagRoad)) {
          max_elsewhere = std::max(max_elsewhere, std::abs(d));
        }
      }
    }
    EXPECT_LE(max_elsewhere, 2.0 * p.plan.mud_amp + 1e-4) << "family " << f;
    EXPECT_GE(p.plan.mud_amp, 0.01);
    EXPECT_LE(p.plan.mud_amp, 0.03);
    EXPECT_GT(changed_in_works, 100) << "family " << f;
  }
}

TEST(TerrainFamilyTest, DayGroundIsTheBareEarthWithoutObjects) {
  SimConfig c = SimConfig::Tiny();
  c.terrain_family = 2;
  c.object_family = 2;
  auto with = SiteSimulator::Create(c);
  c.object_density = 0.0;
  auto without = SiteSimulator::Create(c);
  ASSERT_TRUE(with.ok() && without.ok());
  const DayFlight a = *with->Day(1), b = *without->Day(1);
  EXPECT_GT(a.truth.objects.size(), 5u);
  EXPECT_TRUE(a.truth.ground == b.truth.ground);
}

}  // namespace
}  // namespace digmap::sim::internal
