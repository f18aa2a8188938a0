// Tests for polygon and oriented-box geometry.
#include "core/grid/geometry.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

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
