// Tests of the bird's-eye object image: channels, orientation and nearest fill.
#include "core/classify/birdseye.h"

#include <filesystem>

#include "gtest/gtest.h"
#include "opencv2/imgcodecs.hpp"
#include "tests/core/classify/test_objects.h"

namespace digmap::classify {
namespace {

TEST(BirdsEyeTest, BoxImageHasHeightPitchAndFilledHole) {
  LayeredRaster dem = testing::FlatSite(20, 20);
  std::vector<CellIndex> cells = testing::AddBox(dem, 6, 4, 4, 8, 2.1f);
  dem.at(layers::kElevation).at(7, 7) = kMissing;  // a hole inside the box
  const Layer ground(20, 20, 0.0f);
  absl::StatusOr<DemView> view = DemView::Create(dem, ground);
  ASSERT_TRUE(view.ok());
  absl::StatusOr<ObjectPoints> pts = CollectObjectPoints(*view, cells);
  ASSERT_TRUE(pts.ok());
  absl::StatusOr<cv::Mat> img = BirdsEyeImage(*pts);
  ASSERT_TRUE(img.ok()) << img.status();
  ASSERT_EQ(img->rows, 4);  // across
  ASSERT_EQ(img->cols, 8);  // along the length
  ASSERT_EQ(img->type(), CV_32FC3);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 8; ++c) {
      const cv::Vec3f v = img->at<cv::Vec3f>(r, c);
      EXPECT_FLOAT_EQ(v[0], 2.1f) << r << "," << c;  // the hole is filled from a neighbour
      EXPECT_FLOAT_EQ(v[1], 0.0f);                   // one value per cell
      EXPECT_GE(v[2], 0.0f);
      EXPECT_LE(v[2], 90.0f);
    }
  }
  // Rim pixels see a steep side, the middle of the far end a flat top.
  EXPECT_LT(img->at<cv::Vec3f>(0, 0)[2], 20.0f);
  EXPECT_NEAR(img->at<cv::Vec3f>(2, 6)[2], 90.0f, 1e-3);

  absl::StatusOr<cv::Mat> fixed = BirdsEyeImage(*pts, {.size_px = 32});
  ASSERT_TRUE(fixed.ok());
  EXPECT_EQ(fixed->rows, 32);
  EXPECT_EQ(fixed->cols, 32);
  EXPECT_FLOAT_EQ(fixed->at<cv::Vec3f>(0, 0)[0], 2.1f);  // nearest fill reaches the corner

  const std::string path =
      (std::filesystem::path(::testing::TempDir()) / "birdseye_test.png").string();
  ASSERT_TRUE(WriteBirdsEyePng(*img, path).ok());
  const cv::Mat back = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_EQ(back.rows, 4);
  EXPECT_EQ(back.at<cv::Vec3b>(0, 0)[2], static_cast<uchar>(2.1f / 5.0f * 255.0f + 0.5f));
  EXPECT_FALSE(WriteBirdsEyePng(*img, "/nonexistent-dir/x.png").ok());
}

TEST(BirdsEyeTest, EmptyObjectGivesOnePixel) {
  ObjectPoints none;
  absl::StatusOr<cv::Mat> img = BirdsEyeImage(none);
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img->total(), 1u);
}

}  // namespace
}  // namespace digmap::classify
