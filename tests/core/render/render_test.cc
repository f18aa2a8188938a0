// Tests for the drawing primitives.
#include "core/render/render.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

namespace digmap::render {
namespace {

SiteGrid Grid() {
  SiteGrid g;
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.cell_size = 0.5;
  g.rows = 40;
  g.cols = 60;
  return g;
}

TEST(RenderTest, HillshadeFlatIsUniformAndNaNIsBlack) {
  Layer h(10, 10, 5.0f);
  h.at(3, 3) = kMissing;
  const cv::Mat img = Hillshade(h, 0.25);
  ASSERT_EQ(img.type(), CV_8UC3);
  EXPECT_EQ(img.at<cv::Vec3b>(3, 3), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(img.at<cv::Vec3b>(0, 0), img.at<cv::Vec3b>(9, 9));
  EXPECT_GT(img.at<cv::Vec3b>(0, 0)[0], 100);
}

TEST(RenderTest, HillshadeLitSlopeBrighterThanShadedSlope) {
  // Light from the north-west: a slope facing north-west is brighter than one facing south-east.
  Layer nw(20, 20), se(20, 20);
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 20; ++c) {
      nw.at(r, c) = 0.2f * (r + c);  // rises to the south-east: faces north-west
      se.at(r, c) = -0.2f * (r + c);
    }
  EXPECT_GT(Hillshade(nw, 0.25).at<cv::Vec3b>(10, 10)[0],
            Hillshade(se, 0.25).at<cv::Vec3b>(10, 10)[0]);
}

TEST(RenderTest, PixelOfCellCenterIsTheCell) {
  const SiteGrid g = Grid();
  const cv::Point2d p = ToPixel(g, g.CellCenter({7, 11}));
  EXPECT_NEAR(p.x, 11.0, 1e-9);
  EXPECT_NEAR(p.y, 7.0, 1e-9);
}

TEST(RenderTest, FilledPolygonColoursInsideOnly) {
  const SiteGrid g = Grid();
  cv::Mat img(g.rows, g.cols, CV_8UC3, cv::Scalar(0, 0, 0));
  const OrientedBox box{g.CellCenter({20, 30}), 10.0, 5.0, 0.0};
  DrawPolygon(img, g, box.ToPolygon(), ClassColor(ObjectClass::kDumpTruck), -1);
  EXPECT_EQ(img.at<cv::Vec3b>(20, 30), cv::Vec3b(30, 30, 230));  // BGR
  EXPECT_EQ(img.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
}

TEST(RenderTest, PngRoundTrip) {
  cv::Mat img(8, 9, CV_8UC3, cv::Scalar(1, 2, 3));
  auto bytes = EncodePng(img);
  ASSERT_TRUE(bytes.ok());
  const cv::Mat back = cv::imdecode(*bytes, cv::IMREAD_COLOR);
  ASSERT_EQ(back.rows, 8);
  EXPECT_EQ(back.at<cv::Vec3b>(4, 4), cv::Vec3b(1, 2, 3));
  EXPECT_FALSE(EncodePng(cv::Mat()).ok());
  EXPECT_FALSE(WritePng(img, "/nonexistent-dir/x.png").ok());
}

TEST(RenderTest, ClassColorsAreDistinct) {
  for (ObjectClass a : kAllObjectClasses)
    for (ObjectClass b : kAllObjectClasses) {
      if (a == b) continue;
      const Rgb ca = ClassColor(a), cb = ClassColor(b);
      EXPECT_FALSE(ca.r == cb.r && ca.g == cb.g && ca.b == cb.b);
    }
}

}  // namespace
}  // namespace digmap::render

#include "core/render/site_image.h"

namespace digmap::render {
namespace {

TEST(SiteImageTest, DrawsRegionsAndShrinksToBudget) {
  SiteGrid g;
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.cell_size = 0.25;
  g.rows = 400;
  g.cols = 600;
  Layer elevation(g.rows, g.cols, 10.0f);
  SiteImage in;
  in.grid = &g;
  in.elevation = &elevation;
  in.legend = false;
  const OrientedBox area{{381075.0, 3951050.0}, 40.0, 20.0, 0.0};
  in.regions.push_back({ObjectClass::kDumpTruck, area.ToPolygon()});
  const cv::Mat full = RenderSiteImage(in);
  ASSERT_EQ(full.rows, 400);
  ASSERT_EQ(full.cols, 600);
  const cv::Point2d inside = ToPixel(g, area.center);
  const cv::Vec3b px = full.at<cv::Vec3b>(static_cast<int>(inside.y), static_cast<int>(inside.x));
  EXPECT_GT(px[2], px[1] + 40) << "dump-truck red should tint the hillshade";  // BGR
  const cv::Vec3b outside = full.at<cv::Vec3b>(10, 10);
  EXPECT_EQ(outside[0], outside[2]) << "grey outside regions";
  // Roads tint their cells sand-coloured (red above blue in BGR), others stay grey.
  Layer roads(g.rows, g.cols, 0.0f);
  for (int c = 0; c < g.cols; ++c) roads.at(5, c) = 1.0f;
  in.surface = &roads;
  const cv::Mat with_roads = RenderSiteImage(in);
  const cv::Vec3b road_px = with_roads.at<cv::Vec3b>(5, 10),
                  off_px = with_roads.at<cv::Vec3b>(20, 10);
  EXPECT_GT(road_px[2], road_px[0] + 30);
  EXPECT_EQ(off_px[0], off_px[2]);
  in.surface = nullptr;
  const cv::Mat small = RenderSiteImage(in, 60000);
  EXPECT_LE(static_cast<std::int64_t>(small.total()), 60000);
  EXPECT_GT(static_cast<std::int64_t>(small.total()), 50000);
}

}  // namespace
}  // namespace digmap::render
