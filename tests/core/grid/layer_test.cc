// Tests for single layers.
#include "core/grid/layer.h"

#include <gtest/gtest.h>

namespace digmap {
namespace {

TEST(LayerTest, DefaultFillIsMissing) {
  Layer l(3, 4);
  EXPECT_EQ(l.size(), 12);
  EXPECT_TRUE(IsMissing(l.at(2, 3)));
  EXPECT_EQ(l.CountValid(), 0);
  const auto s = l.ComputeStats();
  EXPECT_EQ(s.valid, 0);
  EXPECT_TRUE(std::isnan(s.mean));
}

TEST(LayerTest, StatsIgnoreNaN) {
  Layer l(2, 2);
  l.at(0, 0) = 1.0f;
  l.at(1, 1) = 3.0f;
  const auto s = l.ComputeStats();
  EXPECT_EQ(s.valid, 2);
  EXPECT_FLOAT_EQ(s.min, 1.0f);
  EXPECT_FLOAT_EQ(s.max, 3.0f);
  EXPECT_DOUBLE_EQ(s.mean, 2.0);
}

TEST(LayerTest, ValueSemantics) {
  Layer a(2, 3, 0.0f);
  Layer b = a;
  b.at(1, 2) = 5.0f;
  EXPECT_FLOAT_EQ(a.at(1, 2), 0.0f);
  EXPECT_FALSE(a == b);
  b.at(1, 2) = 0.0f;
  EXPECT_TRUE(a == b);
}

TEST(LayerTest, NaNLayersCompareEqual) {
  EXPECT_TRUE(Layer(2, 2) == Layer(2, 2));
  EXPECT_FALSE(Layer(2, 2) == Layer(2, 3));
}

TEST(LayerTest, CheckedAccessOutside) {
  Layer l(2, 2, 1.0f);
  EXPECT_FLOAT_EQ(l.ValueOr({-1, 0}, -7.0f), -7.0f);
  EXPECT_FLOAT_EQ(l.ValueOr({1, 2}, -7.0f), -7.0f);
  EXPECT_FLOAT_EQ(l.ValueOr({1, 1}, -7.0f), 1.0f);
}

TEST(LayerTest, ResetReusesAllocation) {
  Layer l(100, 100, 0.0f);
  const float* before = l.data();
  l.Reset(50, 100, 2.0f);
  EXPECT_EQ(l.data(), before);
  EXPECT_EQ(l.rows(), 50);
  EXPECT_FLOAT_EQ(l.at(49, 99), 2.0f);
}

}  // namespace
}  // namespace digmap
