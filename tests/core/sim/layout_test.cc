// The randomized layout (layout 2): zones as rotated rectangles and polygons that do not
// overlap each other or the roads, every class present, roads forming the drive's route.
#include "core/sim/layout.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/sim/site_simulator.h"

namespace digmap::sim {
namespace {

// Separating-axis overlap of two polygons (convex).
bool ConvexOverlap(const Polygon& a, const Polygon& b, double margin) {
  for (const Polygon* p : {&a, &b}) {
    for (std::size_t i = 0; i < p->size(); ++i) {
      const WorldPoint q0 = (*p)[i], q1 = (*p)[(i + 1) % p->size()];
      const double nx = -(q1.y - q0.y), ny = q1.x - q0.x, n = std::hypot(nx, ny);
      if (n < 1e-9) continue;
      double a0 = 1e30, a1 = -1e30, b0 = 1e30, b1 = -1e30;
      for (const WorldPoint& v : a)
        a0 = std::min(a0, (v.x * nx + v.y * ny) / n), a1 = std::max(a1, (v.x * nx + v.y * ny) / n);
      for (const WorldPoint& v : b)
        b0 = std::min(b0, (v.x * nx + v.y * ny) / n), b1 = std::max(b1, (v.x * nx + v.y * ny) / n);
      if (a1 + margin <= b0 || b1 + margin <= a0) return false;
    }
  }
  return true;
}

TEST(RandomLayoutTest, ZonesAreValidAndDiffer) {
  struct Case {
    double w, h;
    std::uint64_t seed;
  };
  std::set<std::string> signatures;
  for (const Case& k : {Case{60, 40, 1}, Case{200, 150, 2}, Case{200, 150, 3}, Case{420, 300, 4},
                        Case{200, 150, 5}}) {
    SimConfig c = SimConfig::Default();
    c.width_m = k.w, c.height_m = k.h, c.seed = k.seed, c.layout = 2;
    c.num_days = 4;
    auto sim = SiteSimulator::Create(c);
    ASSERT_TRUE(sim.ok()) << sim.status();
    const SiteTruth& site = sim->site();
    std::set<ObjectClass> classes;
    std::vector<const UsualArea*> day0;
    int polygons = 0;
    for (const UsualArea& a : site.areas) {
      classes.insert(a.object_class);
      polygons += a.polygon.size() > 4 ? 1 : 0;
      for (const WorldPoint& p : a.polygon) EXPECT_TRUE(site.grid.Contains(p)) << k.seed;
      if (a.first_day == 0) day0.push_back(&a);
    }
    EXPECT_EQ(classes.size(), 6u) << "seed " << k.seed;  // every class with usual areas
    for (std::size_t i = 0; i < day0.size(); ++i)
      for (std::size_t j = i + 1; j < day0.size(); ++j)
        EXPECT_FALSE(ConvexOverlap(day0[i]->polygon, day0[j]->polygon, 1.0)) << k.seed;
    // No zone on a road.
    for (std::size_t r = 1; r < site.roads.size(); ++r) {
      const auto& road = site.roads[r];
      for (std::size_t s = 0; s + 1 < road.size(); ++s) {
        OrientedBox box;
        box.center = {0.5 * (road[s].x + road[s + 1].x), 0.5 * (road[s].y + road[s + 1].y)};
        box.length = std::hypot(road[s + 1].x - road[s].x, road[s + 1].y - road[s].y);
        box.width = site.road_width;
        box.yaw = std::atan2(road[s + 1].y - road[s].y, road[s + 1].x - road[s].x);
        for (const UsualArea* a : day0)
          EXPECT_FALSE(ConvexOverlap(a->polygon, box.ToPolygon(), 0.5));
      }
    }
    EXPECT_GE(site.road_width, 5.0);
    EXPECT_LE(site.road_width, 10.0);
    EXPECT_TRUE(site.grid.Contains(site.entrance.position));
    EXPECT_GE(site.change_day, 0);
    EXPECT_GT(sim->Drive().size(), 10u);
    std::string sig;
    for (const UsualArea& a : site.areas) sig += std::to_string(std::lround(a.polygon[0].x));
    signatures.insert(sig);
    (void)polygons;
    // A day builds (classic objects on the random layout).
    auto day = sim->Day(1);
    ASSERT_TRUE(day.ok());
    EXPECT_TRUE(day->truth.cells_are_true_surface);
    EXPECT_GT(day->truth.objects.size(), 5u);
  }
  EXPECT_EQ(signatures.size(), 5u);
}

TEST(RandomLayoutTest, SomeZonesArePolygonsAndSomeRotated) {
  int polygons = 0, rotated = 0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    SimConfig c = SimConfig::Default();
    c.seed = seed, c.layout = 2, c.terrain_family = 1;
    internal::LayoutData lay;
    SiteGrid grid;
    grid.rows = 600, grid.cols = 800, grid.cell_size = 0.25;
    internal::BuildRandomLayout(c, grid, &lay);
    for (const internal::AreaDef& a : lay.areas) {
      polygons += a.poly.size() > 4 ? 1 : 0;
      rotated += std::abs(std::remainder(a.yaw, 3.14159265358979 / 2)) > 0.05 ? 1 : 0;
    }
    EXPECT_FALSE(lay.pit_frames.empty());
    EXPECT_FALSE(lay.fills.empty());
    EXPECT_FALSE(lay.strips.empty());
  }
  EXPECT_GT(polygons, 5);
  EXPECT_GT(rotated, 20);
}

}  // namespace
}  // namespace digmap::sim
