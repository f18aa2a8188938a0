// Cell unions as polygons: orientation, holes, corner contacts, and GEOS validity and exact
// area on random cell sets.
#include "core/export/cell_polygons.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <set>

#include "ogr_geometry.h"
#include "tests/core/plan/test_maps.h"

namespace digmap::exporting {
namespace {

using plan::testing::Grid;

std::unique_ptr<OGRMultiPolygon> ToOgr(const std::vector<CellPolygon>& polys) {
  auto multi = std::make_unique<OGRMultiPolygon>();
  auto ring = [](const Polygon& pts) {
    auto r = new OGRLinearRing();
    for (const WorldPoint& p : pts) r->addPoint(p.x, p.y);
    r->addPoint(pts.front().x, pts.front().y);
    return r;
  };
  for (const CellPolygon& p : polys) {
    auto poly = new OGRPolygon();
    poly->addRingDirectly(ring(p.shell));
    for (const Polygon& h : p.holes) poly->addRingDirectly(ring(h));
    multi->addGeometryDirectly(poly);
  }
  return multi;
}

TEST(CellPolygonsTest, BlockIsOneCounterClockwiseRectangle) {
  const SiteGrid g = Grid(10, 10);
  const auto polys = CellUnionPolygons(g, {{2, 3}, {2, 4}, {3, 3}, {3, 4}, {4, 3}, {4, 4}});
  ASSERT_EQ(polys.size(), 1u);
  ASSERT_EQ(polys[0].shell.size(), 4u);
  EXPECT_TRUE(polys[0].holes.empty());
  EXPECT_NEAR(SignedArea(polys[0].shell), 6 * 0.0625, 1e-9);  // counter-clockwise
  // Corners: west edge at col 3, east at col 5, north at row 2, south at row 5.
  double min_x = 1e18, max_x = -1e18, min_y = 1e18, max_y = -1e18;
  for (const WorldPoint& p : polys[0].shell) {
    min_x = std::min(min_x, p.x);
    max_x = std::max(max_x, p.x);
    min_y = std::min(min_y, p.y);
    max_y = std::max(max_y, p.y);
  }
  EXPECT_DOUBLE_EQ(min_x, 381000.75);
  EXPECT_DOUBLE_EQ(max_x, 381001.25);
  EXPECT_DOUBLE_EQ(max_y, 3951000.0 + 2.5 - 0.5);
  EXPECT_DOUBLE_EQ(min_y, 3951000.0 + 2.5 - 1.25);
}

TEST(CellPolygonsTest, RingHasAClockwiseHole) {
  const SiteGrid g = Grid(10, 10);
  std::vector<CellIndex> cells;
  for (int r = 1; r < 4; ++r)
    for (int c = 1; c < 4; ++c)
      if (r != 2 || c != 2) cells.push_back({r, c});
  const auto polys = CellUnionPolygons(g, cells);
  ASSERT_EQ(polys.size(), 1u);
  ASSERT_EQ(polys[0].holes.size(), 1u);
  EXPECT_EQ(polys[0].holes[0].size(), 4u);
  EXPECT_NEAR(SignedArea(polys[0].holes[0]), -0.0625, 1e-9);
  auto ogr = ToOgr(polys);
  EXPECT_TRUE(ogr->IsValid());
  EXPECT_NEAR(ogr->get_Area(), 8 * 0.0625, 1e-9);
}

// Cells meeting only at corners: separate polygons, a hole touching its shell, two holes
// touching each other; each case valid with the exact area.
TEST(CellPolygonsTest, CornerContactsStayValid) {
  const SiteGrid g = Grid(12, 12);
  struct Case {
    const char* name;
    std::vector<CellIndex> cells;
    std::size_t polygons;
    std::size_t holes;
  };
  std::vector<Case> cases;
  cases.push_back({"diagonal pair", {{1, 1}, {2, 2}}, 2, 0});
  // A C shape closed at a corner: the enclosed cell becomes a hole touching the shell.
  cases.push_back({"pinched hole", {{1, 1}, {1, 2}, {1, 3}, {2, 1}, {3, 1}, {3, 2}, {2, 3}}, 1, 1});
  {
    // 3 x 3 ring whose hole is the centre, with the north-east corner cell missing: the
    // hole opens to the outside at a corner only.
    std::vector<CellIndex> c;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k)
        if (!(r == 1 && k == 1) && !(r == 0 && k == 2)) c.push_back({r + 4, k + 4});
    cases.push_back({"hole open at a corner", c, 1, 1});
  }
  {
    std::vector<CellIndex> c;  // 4 x 4 block without two diagonal inner cells
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k)
        if (!(r == 1 && k == 1) && !(r == 2 && k == 2)) c.push_back({r + 6, k + 6});
    cases.push_back({"two holes touching", c, 1, 2});
  }
  {
    std::vector<CellIndex> c;  // a 5 x 5 ring with one cell inside touching it at a corner
    for (int r = 0; r < 5; ++r)
      for (int k = 0; k < 5; ++k)
        if (r == 0 || r == 4 || k == 0 || k == 4) c.push_back({r, k + 6});
    c.push_back({1 + 1, 1 + 1 + 6});  // centre (2, 8): separate island in the hole
    c.push_back({1, 7});              // (1, 7) touches the ring: part of it
    cases.push_back({"island in a hole", c, 2, 1});
  }
  for (const Case& k : cases) {
    const auto polys = CellUnionPolygons(g, k.cells);
    std::set<std::pair<int, int>> unique;
    for (const CellIndex& c : k.cells) unique.insert({c.row, c.col});
    std::size_t holes = 0;
    for (const auto& p : polys) holes += p.holes.size();
    auto ogr = ToOgr(polys);
    EXPECT_EQ(polys.size(), k.polygons) << k.name;
    EXPECT_EQ(holes, k.holes) << k.name;
    EXPECT_TRUE(ogr->IsValid()) << k.name;
    EXPECT_NEAR(ogr->get_Area(), unique.size() * 0.0625, 1e-9) << k.name;
  }
}

TEST(CellPolygonsTest, RandomCellSetsAreValidWithExactAreaAndMembership) {
  const SiteGrid g = Grid(40, 40);
  std::mt19937 rng(17);
  int cases = 0;
  for (double fill : {0.25, 0.45, 0.6, 0.8}) {
    for (int rep = 0; rep < 60; ++rep, ++cases) {
      const int n = 6 + rep % 11;
      std::bernoulli_distribution on(fill);
      std::vector<CellIndex> cells;
      std::vector<bool> in(static_cast<std::size_t>(n) * n, false);
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c)
          if (on(rng)) {
            cells.push_back({r + 5, c + 5});
            in[static_cast<std::size_t>(r) * n + c] = true;
          }
      if (!cells.empty() && rep % 4 == 0) cells.push_back(cells.front());  // a duplicate
      const auto polys = CellUnionPolygons(g, cells);
      auto ogr = ToOgr(polys);
      ASSERT_TRUE(ogr->IsValid()) << "fill " << fill << " rep " << rep;
      std::size_t count = 0;
      for (bool b : in) count += b ? 1 : 0;
      ASSERT_NEAR(ogr->get_Area(), count * 0.0625, 1e-9);
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c) {
          const WorldPoint p = g.CellCenter({r + 5, c + 5});
          OGRPoint pt(p.x, p.y);
          ASSERT_EQ(ogr->Contains(&pt), in[static_cast<std::size_t>(r) * n + c])
              << "fill " << fill << " rep " << rep << " cell " << r << "," << c;
        }
    }
  }
  EXPECT_EQ(cases, 240);
  EXPECT_TRUE(CellUnionPolygons(g, {}).empty());
  EXPECT_TRUE(CellUnionPolygons(g, {{-1, 3}, {40, 0}}).empty());  // outside the grid
}

}  // namespace
}  // namespace digmap::exporting
