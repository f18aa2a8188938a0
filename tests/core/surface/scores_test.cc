// Known-answer tests of the surface confusion counts.
#include "core/surface/scores.h"

#include <cmath>
#include <vector>

#include "core/surface/colour_depth.h"
#include "gtest/gtest.h"

namespace digmap::surface {
namespace {

// Labels 0 0 0 1 1 2 (and one unlabelled), predictions 0 0 1 1 undefined 2 (and 0):
// accuracy 4/6; IoU 0: 2/3; 1: 1/3 (label {3,4}, predicted {2,3}); 2: 1; mean 2/3.
TEST(SurfaceConfusionTest, HandComputedCounts) {
  SurfaceConfusion c(3);
  const std::vector<std::uint8_t> labels = {0, 0, 0, 1, 1, 2, kUndefined};
  const std::vector<std::uint8_t> predicted = {0, 0, 1, 1, kUndefined, 2, 0};
  ASSERT_TRUE(c.Add(predicted, labels).ok());
  EXPECT_EQ(c.cells(), 6);
  EXPECT_EQ(c.label_cells(0), 3);
  EXPECT_EQ(c.label_cells(1), 2);
  EXPECT_DOUBLE_EQ(c.accuracy(), 4.0 / 6.0);
  EXPECT_DOUBLE_EQ(c.iou(0), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(c.iou(1), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(c.iou(2), 1.0);
  EXPECT_DOUBLE_EQ(c.mean_iou(), 2.0 / 3.0);
  // A second fold adds up.
  ASSERT_TRUE(c.Add(std::vector<std::uint8_t>{2}, std::vector<std::uint8_t>{2}).ok());
  EXPECT_EQ(c.cells(), 7);
  EXPECT_DOUBLE_EQ(c.accuracy(), 5.0 / 7.0);
}

TEST(SurfaceConfusionTest, EmptyAndMismatched) {
  SurfaceConfusion c(2);
  EXPECT_TRUE(std::isnan(c.accuracy()));
  EXPECT_TRUE(std::isnan(c.iou(0)));
  EXPECT_TRUE(std::isnan(c.mean_iou()));
  EXPECT_FALSE(c.Add(std::vector<std::uint8_t>{0, 1}, std::vector<std::uint8_t>{0}).ok());
  EXPECT_EQ(c.cells(), 0);
}

}  // namespace
}  // namespace digmap::surface
