// Known-answer tests of the feature vector (the paper's 80 values and the shape statistics)
// on hand-computable boxes.
#include "core/classify/features.h"

#include <numeric>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/classify/test_objects.h"

namespace digmap::classify {
namespace {

using testing::AddBox;
using testing::FlatSite;

FeatureVector FeaturesOf(const LayeredRaster& dem, const std::vector<CellIndex>& cells) {
  static Layer ground;
  ground = Layer(dem.grid().rows, dem.grid().cols, 0.0f);
  absl::StatusOr<DemView> view = DemView::Create(dem, ground);
  EXPECT_TRUE(view.ok()) << view.status();
  absl::StatusOr<FeatureVector> f = ComputeObjectFeatures(*view, cells);
  EXPECT_TRUE(f.ok()) << f.status();
  return *f;
}

int AngleBin(int yaw_bin, int pitch_bin) {
  return kAngleBinOffset + yaw_bin * kNumPitchBins + pitch_bin;
}

TEST(FeaturesTest, NamesAreUniqueAndCoverAll) {
  std::set<std::string> names;
  for (int i = 0; i < kNumFeatures; ++i) names.insert(FeatureName(i));
  EXPECT_EQ(names.size(), static_cast<std::size_t>(kNumFeatures));
  EXPECT_EQ(kNumFeatures, 105);
  EXPECT_EQ(FeatureName(kAreaOffset), "area");
  EXPECT_EQ(FeatureName(kTopShareOffset), "top_share");
  EXPECT_EQ(FeatureName(kHeightOffset), "height");
  EXPECT_EQ(FeatureName(kAngleBinOffset + 7), "angle_bin_y1_p2");
  EXPECT_EQ(FeatureName(kSliceWidthOffset + 4), "slice1_width_mean");
}

TEST(FeaturesTest, FlatBoxKnownEigenvaluesDimensionsAndBins) {
  LayeredRaster dem = FlatSite(20, 20);
  // 4 rows x 8 cols = 1 m x 2 m, 2.1 m high; one point per cell.
  const std::vector<CellIndex> cells = AddBox(dem, 8, 6, 4, 8, 2.1f);
  const FeatureVector f = FeaturesOf(dem, cells);
  const double cs2 = 0.0625;
  EXPECT_NEAR(f[0], cs2 * (64 - 1) / 12.0, 1e-5);  // along the length
  EXPECT_NEAR(f[1], cs2 * (16 - 1) / 12.0, 1e-5);  // across
  EXPECT_NEAR(f[2], 0.0, 1e-6);                    // flat top
  EXPECT_FLOAT_EQ(f[kHeightOffset], 2.1f);
  EXPECT_NEAR(f[kWidthOffset], 1.0, 1e-6);
  EXPECT_NEAR(f[kLengthOffset], 2.0, 1e-6);
  // All points in the bin [2.0, 2.25).
  for (int k = 0; k < kNumHeightBins; ++k) {
    EXPECT_FLOAT_EQ(f[kHeightBinOffset + k], k == 6 ? 1.0f : 0.0f) << k;
  }
  // Normals: 12 interior cells flat (pitch 90, bin 4); 12 long-edge cells face across
  // (yaw 90 -> bin 2), 4 short-edge cells face along (yaw 0 -> bin 0), 4 corners at 45 or
  // 135 deg; edge slope = 2.1 / (2 * 0.25) -> pitch 13.4 deg (bin 0); corner slope
  // sqrt(2) * 2.1 / 0.75 -> pitch 14.2 deg.
  EXPECT_NEAR(f[AngleBin(0, 4)], 12.0 / 32, 1e-6);
  EXPECT_NEAR(f[AngleBin(2, 0)], 12.0 / 32, 1e-6);
  EXPECT_NEAR(f[AngleBin(0, 0)], 4.0 / 32, 1e-6);
  EXPECT_NEAR(f[AngleBin(1, 0)] + f[AngleBin(3, 0)], 4.0 / 32, 1e-6);
  const float angle_sum = std::accumulate(f.begin() + kAngleBinOffset,
                                          f.begin() + kSliceHeightOffset, 0.0f);
  EXPECT_NEAR(angle_sum, 1.0, 1e-5);
  for (int s = 0; s < kNumSlices; ++s) {
    EXPECT_FLOAT_EQ(f[kSliceHeightOffset + 3 * s + 0], 2.1f) << s;
    EXPECT_FLOAT_EQ(f[kSliceHeightOffset + 3 * s + 1], 2.1f) << s;
    EXPECT_NEAR(f[kSliceHeightOffset + 3 * s + 2], 0.0, 1e-6) << s;
    EXPECT_NEAR(f[kSliceWidthOffset + 3 * s + 0], 1.0, 1e-6) << s;
    EXPECT_NEAR(f[kSliceWidthOffset + 3 * s + 1], 1.0, 1e-6) << s;
    EXPECT_NEAR(f[kSliceWidthOffset + 3 * s + 2], 0.0, 1e-6) << s;
  }
}

TEST(FeaturesTest, RotatedBoxGivesTheSameFeatures) {
  LayeredRaster a = FlatSite(30, 30);
  LayeredRaster b = FlatSite(30, 30);
  const FeatureVector fa = FeaturesOf(a, AddBox(a, 10, 5, 4, 12, 1.7f));
  const FeatureVector fb = FeaturesOf(b, AddBox(b, 5, 10, 12, 4, 1.7f));
  for (int i = 0; i < kNumFeatures; ++i) EXPECT_NEAR(fa[i], fb[i], 1e-5) << FeatureName(i);
}

TEST(FeaturesTest, SteppedBoxSlicesPutTheHighEndLast) {
  for (bool high_east : {true, false}) {
    LayeredRaster dem = FlatSite(20, 20);
    // 4 rows x 10 cols: 5 columns at 1.0 m and 5 at 3.0 m.
    std::vector<CellIndex> cells = AddBox(dem, 5, 5, 4, 5, high_east ? 1.0f : 3.0f);
    std::vector<CellIndex> east = AddBox(dem, 5, 10, 4, 5, high_east ? 3.0f : 1.0f);
    cells.insert(cells.end(), east.begin(), east.end());
    const FeatureVector f = FeaturesOf(dem, cells);
    SCOPED_TRACE(high_east);
    EXPECT_NEAR(f[kLengthOffset], 2.5, 1e-6);
    EXPECT_FLOAT_EQ(f[kHeightBinOffset + 2], 0.5f);   // 1.0 m
    EXPECT_FLOAT_EQ(f[kHeightBinOffset + 10], 0.5f);  // 3.0 m
    // Slices of 0.5 m = 2 columns: {1,1}, {1,1}, {1,3}, {3,3}, {3,3}.
    const float expect_max[] = {1, 1, 3, 3, 3};
    const float expect_mean[] = {1, 1, 2, 3, 3};
    const float expect_var[] = {0, 0, 1, 0, 0};
    for (int s = 0; s < kNumSlices; ++s) {
      EXPECT_NEAR(f[kSliceHeightOffset + 3 * s + 0], expect_max[s], 1e-5) << s;
      EXPECT_NEAR(f[kSliceHeightOffset + 3 * s + 1], expect_mean[s], 1e-5) << s;
      EXPECT_NEAR(f[kSliceHeightOffset + 3 * s + 2], expect_var[s], 1e-5) << s;
    }
    EXPECT_NEAR(f[2], 0.0, 0.2);  // smallest eigenvalue: not the height variance of 1
  }
}

TEST(FeaturesTest, ThreeBandCellsGiveOnePointPerCellFromTheTop) {
  SiteGrid grid;
  grid.rows = 10;
  grid.cols = 10;
  LayeredRaster dem(grid);
  Layer& mx = dem.Add(layers::kMax, 0.0f);
  Layer& mn = dem.Add(layers::kMin, 0.0f);
  Layer& me = dem.Add(layers::kMean, 0.0f);
  // Row 4 (full cells): 3 distinct values, one of them below 0.5 m. Row 5: one value.
  for (int c = 4; c < 6; ++c) {
    mx.at(4, c) = 2.0f;
    mn.at(4, c) = 0.3f;
    me.at(4, c) = 1.5f;
    mx.at(5, c) = mn.at(5, c) = me.at(5, c) = 2.0f;
  }
  const Layer ground(10, 10, 0.0f);
  absl::StatusOr<DemView> view = DemView::Create(dem, ground);
  ASSERT_TRUE(view.ok());
  EXPECT_EQ(view->num_value_layers(), 3);
  const std::vector<CellIndex> cells = {{4, 4}, {4, 5}, {5, 4}, {5, 5}};
  absl::StatusOr<ObjectPoints> pts = CollectObjectPoints(*view, cells);
  ASSERT_TRUE(pts.ok());
  // One point per cell, its top value, however many values the sensor gave the cell.
  ASSERT_EQ(pts->points.size(), 4u);
  for (const auto& p : pts->points) EXPECT_FLOAT_EQ(p.h, 2.0f);
  // The per-cell spread (bird's-eye images) still sees every value.
  EXPECT_FLOAT_EQ(pts->cell_min[0], 0.3f);
  EXPECT_FLOAT_EQ(pts->cell_max[0], 2.0f);
  EXPECT_FLOAT_EQ(pts->cell_min[2], 2.0f);
}

TEST(FeaturesTest, HeightsAreAboveTheGivenGround) {
  LayeredRaster dem = FlatSite(10, 10);
  Layer& e = dem.at(layers::kElevation);
  Layer ground(10, 10, 100.0f);
  for (int i = 0; i < e.size(); ++i) e.data()[i] = 100.0f;
  std::vector<CellIndex> cells;
  for (int c = 2; c < 6; ++c) {
    e.at(3, c) = 101.3f;
    cells.push_back({3, c});
  }
  absl::StatusOr<DemView> view = DemView::Create(dem, ground);
  ASSERT_TRUE(view.ok());
  absl::StatusOr<FeatureVector> f = ComputeObjectFeatures(*view, cells);
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR((*f)[kHeightOffset], 1.3, 1e-4);
  EXPECT_FLOAT_EQ((*f)[kHeightBinOffset + 3], 1.0f);
}

TEST(FeaturesTest, EmptyObjectGivesZeros) {
  LayeredRaster dem = FlatSite(10, 10);
  const Layer ground(10, 10, 0.0f);
  absl::StatusOr<DemView> view = DemView::Create(dem, ground);
  ASSERT_TRUE(view.ok());
  const std::vector<CellIndex> cells = {{1, 1}, {1, 2}, {-5, 3}};  // flat, one outside
  absl::StatusOr<FeatureVector> f = ComputeObjectFeatures(*view, cells);
  ASSERT_TRUE(f.ok());
  for (float v : *f) EXPECT_EQ(v, 0.0f);
}

TEST(FeaturesTest, RejectsBadInputs) {
  SiteGrid grid;
  grid.rows = grid.cols = 4;
  LayeredRaster no_layers(grid);
  const Layer ground(4, 4, 0.0f);
  EXPECT_EQ(DemView::Create(no_layers, ground).status().code(),
            absl::StatusCode::kInvalidArgument);
  LayeredRaster dem = FlatSite(4, 4);
  EXPECT_EQ(DemView::Create(dem, Layer(3, 4, 0.0f)).status().code(),
            absl::StatusCode::kInvalidArgument);
  absl::StatusOr<DemView> view = DemView::Create(dem, ground);
  ASSERT_TRUE(view.ok());
  FeatureParams bad;
  bad.height_bin_m = 0.5f;
  EXPECT_EQ(CollectObjectPoints(*view, {}, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace digmap::classify
