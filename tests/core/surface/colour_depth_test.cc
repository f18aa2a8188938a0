// Known-answer tests of the colour+depth surface classifier.
#include "core/surface/colour_depth.h"

#include <cmath>

#include "gtest/gtest.h"

namespace digmap::surface {
namespace {

struct Image {
  int rows, cols;
  std::vector<std::uint8_t> rgb;
  Layer height;
  Image(int r, int c) : rows(r), cols(c), rgb(3 * r * c, 0), height(r, c, 0.0f) {}
  void Set(int r, int c, std::uint8_t red, std::uint8_t green, std::uint8_t blue, float h) {
    const std::size_t i = 3 * (static_cast<std::size_t>(r) * cols + c);
    rgb[i] = red;
    rgb[i + 1] = green;
    rgb[i + 2] = blue;
    height.at(r, c) = h;
  }
  [[nodiscard]] ColourDepthImage View() const { return {rows, cols, rgb, &height}; }
};

ColourDepthParams Plain(int t) {
  ColourDepthParams p;
  p.grid_cells = t;
  p.blur_kernel = 1;
  p.max_depth_m = 4.0;
  return p;
}

TEST(ColourDepthTest, KeysDiscretizeEachAxisIntoTCells) {
  // t = 4: colour cells of 64 levels, height cells of 1 m (max 4 m).
  Image im(1, 3);
  im.Set(0, 0, 0, 63, 64, 0.0f);            // (0, 0, 1, 0)
  im.Set(0, 1, 255, 128, 191, 2.5f);        // (3, 2, 2, 2)
  im.Set(0, 2, 10, 10, 10, std::nanf(""));  // NaN height counts as 0; 9 m clamps below
  auto c = ColourDepthClassifier::Create(Plain(4), {"a"});
  ASSERT_TRUE(c.ok());
  auto k = c->Keys(im.View());
  ASSERT_TRUE(k.ok()) << k.status();
  auto key = [](int r, int g, int b, int d) { return ((r * 4 + g) * 4 + b) * 4 + d; };
  EXPECT_EQ((*k)[0], static_cast<std::uint32_t>(key(0, 0, 1, 0)));
  EXPECT_EQ((*k)[1], static_cast<std::uint32_t>(key(3, 2, 2, 2)));
  EXPECT_EQ((*k)[2], static_cast<std::uint32_t>(key(0, 0, 0, 0)));
  im.height.at(0, 2) = 9.0f;
  k = c->Keys(im.View());
  EXPECT_EQ((*k)[2], static_cast<std::uint32_t>(key(0, 0, 0, 3)));
}

// Counts, argmax, ties and empty grid cells, by hand: three cells of one feature point
// labelled road, road, vehicle -> road; two of another labelled 1 / 2 -> tie.
TEST(ColourDepthTest, ArgmaxOfCountsTiesAndEmptyAreUndefined) {
  Image train(1, 5);
  train.Set(0, 0, 200, 200, 200, 0.0f);
  train.Set(0, 1, 200, 200, 200, 0.0f);
  train.Set(0, 2, 200, 200, 200, 0.0f);
  train.Set(0, 3, 30, 120, 30, 0.2f);
  train.Set(0, 4, 30, 120, 30, 0.2f);
  const std::vector<std::uint8_t> labels = {0, 0, 1, 1, 2};
  auto c = ColourDepthClassifier::Create(Plain(8), {"road", "vehicle", "vegetation"});
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(c->Train(train.View(), labels).ok());
  EXPECT_EQ(c->trained_cells(), 5);
  EXPECT_EQ(c->occupied_grid_cells(), 2u);
  const auto keys = *c->Keys(train.View());
  EXPECT_EQ(c->CountsAt(keys[0]), (std::vector<std::uint32_t>{2, 1, 0}));
  EXPECT_EQ(c->CountsAt(keys[3]), (std::vector<std::uint32_t>{0, 1, 1}));

  Image test(1, 3);
  test.Set(0, 0, 210, 205, 220, 0.1f);  // same grid cell as the first (32-level cells)
  test.Set(0, 1, 31, 121, 31, 0.2f);    // the tied grid cell
  test.Set(0, 2, 0, 0, 255, 3.0f);      // never seen
  auto out = c->Classify(test.View());
  ASSERT_TRUE(out.ok());
  EXPECT_EQ((*out)[0], 0);
  EXPECT_EQ((*out)[1], kUndefined);
  EXPECT_EQ((*out)[2], kUndefined);
  // More training breaks the tie; labels outside the classes are skipped.
  Image more(1, 2);
  more.Set(0, 0, 30, 120, 30, 0.2f);
  more.Set(0, 1, 30, 120, 30, 0.2f);
  ASSERT_TRUE(c->Train(more.View(), std::vector<std::uint8_t>{2, kUndefined}).ok());
  EXPECT_EQ((*c->Classify(test.View()))[1], 2);
  EXPECT_EQ(c->trained_cells(), 6);
}

TEST(ColourDepthTest, BoxBlurAveragesTheColourBeforeDiscretizing) {
  // A 3 x 3 image, black except a white centre: the 3 x 3 box blur gives the centre
  // 255 / 9 = 28 (cell 0 of 32 levels at t = 8) instead of 255 (cell 7).
  Image im(3, 3);
  im.Set(1, 1, 255, 255, 255, 0.0f);
  ColourDepthParams p = Plain(8);
  auto plain = ColourDepthClassifier::Create(p, {"a"});
  p.blur_kernel = 3;
  auto blurred = ColourDepthClassifier::Create(p, {"a"});
  ASSERT_TRUE(plain.ok() && blurred.ok());
  EXPECT_EQ((*plain->Keys(im.View()))[4], static_cast<std::uint32_t>(((7 * 8 + 7) * 8 + 7) * 8));
  EXPECT_EQ((*blurred->Keys(im.View()))[4], 0u);
  // The caller's pixels are left as they were.
  EXPECT_EQ(im.rgb[3 * 4], 255);
  EXPECT_EQ((*plain->Keys(im.View()))[4], static_cast<std::uint32_t>(((7 * 8 + 7) * 8 + 7) * 8));
}

TEST(ColourDepthTest, LaplacianDepthMarksHeightEdges) {
  // A 2 m block in the middle of a 5 x 5 flat image: |Laplacian| (3 x 3 aperture) is 0 in
  // the flat corners and large at the block.
  Image im(5, 5);
  im.height.at(2, 2) = 2.0f;
  ColourDepthParams p = Plain(4);
  p.depth = DepthFeature::kLaplacian;
  p.max_depth_m = 16.0;
  auto c = ColourDepthClassifier::Create(p, {"a"});
  ASSERT_TRUE(c.ok());
  const auto k = *c->Keys(im.View());
  EXPECT_EQ(k[0] % 4, 0u);          // corner: flat
  EXPECT_GE(k[2 * 5 + 2] % 4, 1u);  // the block: |laplacian| = 2 * 8 = 16 -> last cell
}

TEST(ColourDepthTest, SerializeRoundTripAndRejectsCorruptBytes) {
  Image im(2, 2);
  im.Set(0, 0, 10, 20, 30, 0.5f);
  im.Set(0, 1, 200, 20, 30, 1.5f);
  im.Set(1, 0, 10, 220, 30, 2.5f);
  im.Set(1, 1, 10, 20, 230, 3.5f);
  auto c = ColourDepthClassifier::Create(Plain(16), {"soil", "road", "vehicle"});
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(c->Train(im.View(), std::vector<std::uint8_t>{0, 1, 2, 2}).ok());
  const std::string bytes = c->Serialize();
  auto back = ColourDepthClassifier::Deserialize(bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->Serialize(), bytes);
  EXPECT_EQ(back->class_names(), c->class_names());
  EXPECT_EQ(*back->Classify(im.View()), *c->Classify(im.View()));
  EXPECT_FALSE(ColourDepthClassifier::Deserialize(bytes.substr(0, bytes.size() - 1)).ok());
  EXPECT_FALSE(ColourDepthClassifier::Deserialize(bytes + "x").ok());
  std::string other = bytes;
  other[0] = 'X';
  EXPECT_FALSE(ColourDepthClassifier::Deserialize(other).ok());
  other = bytes;
  other[4] = 9;  // version
  EXPECT_FALSE(ColourDepthClassifier::Deserialize(other).ok());
  other = bytes;
  other[other.size() - 1] ^= 0x7f;  // a count: no longer adds up
  EXPECT_FALSE(ColourDepthClassifier::Deserialize(other).ok());
  EXPECT_FALSE(ColourDepthClassifier::Deserialize("").ok());
}

TEST(ColourDepthTest, RejectsBadParamsAndSizes) {
  ColourDepthParams p;
  p.grid_cells = 1;
  EXPECT_FALSE(ColourDepthClassifier::Create(p, {"a"}).ok());
  p = {};
  p.blur_kernel = 4;
  EXPECT_FALSE(ColourDepthClassifier::Create(p, {"a"}).ok());
  p = {};
  p.max_depth_m = std::nan("");
  EXPECT_FALSE(ColourDepthClassifier::Create(p, {"a"}).ok());
  EXPECT_FALSE(ColourDepthClassifier::Create({}, {}).ok());
  auto c = ColourDepthClassifier::Create({}, {"a"});
  ASSERT_TRUE(c.ok());
  Image im(2, 2);
  ColourDepthImage v = im.View();
  v.rgb = v.rgb.subspan(0, 11);
  EXPECT_EQ(c->Classify(v).status().code(), absl::StatusCode::kInvalidArgument);
  v = im.View();
  v.height = nullptr;
  EXPECT_EQ(c->Classify(v).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(c->Train(im.View(), std::vector<std::uint8_t>(3, 0)).code(),
            absl::StatusCode::kInvalidArgument);
}

// t = 128: more keys than the dense decision table holds; the map answers the same.
TEST(ColourDepthTest, LargeGridsDecideThroughTheMap) {
  Image im(1, 2);
  im.Set(0, 0, 1, 2, 3, 0.0f);
  im.Set(0, 1, 250, 2, 3, 5.0f);
  auto c = ColourDepthClassifier::Create(Plain(128), {"a", "b"});
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(c->Train(im.View(), std::vector<std::uint8_t>{0, 1}).ok());
  EXPECT_EQ(*c->Classify(im.View()), (std::vector<std::uint8_t>{0, 1}));
}

// Two buildings of 3 x 2 and 1 x 1 cells at 1 m: their centroids in world coordinates, the
// small one below the area limit.
TEST(ClassAreasTest, CentroidsAndAreasOfOneClass) {
  SiteGrid g;
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.cell_size = 1.0;
  g.rows = 6;
  g.cols = 8;
  Layer labels(6, 8);  // NaN
  for (int r = 1; r <= 2; ++r)
    for (int c = 2; c <= 4; ++c) labels.at(r, c) = 3.0f;
  labels.at(5, 7) = 3.0f;
  labels.at(4, 0) = 1.0f;  // another class
  auto areas = ClassAreas(labels, g, 3.0f, 0.5);
  ASSERT_TRUE(areas.ok()) << areas.status();
  ASSERT_EQ(areas->size(), 2u);
  // Columns 2-4 -> x 381002.5 .. 381004.5, mean 381003.5; rows 1-2 -> y 3951004.5, 3951003.5.
  EXPECT_DOUBLE_EQ((*areas)[0].centroid.x, 381003.5);
  EXPECT_DOUBLE_EQ((*areas)[0].centroid.y, 3951004.0);
  EXPECT_DOUBLE_EQ((*areas)[0].area_m2, 6.0);
  EXPECT_DOUBLE_EQ((*areas)[1].centroid.x, 381007.5);
  EXPECT_DOUBLE_EQ((*areas)[1].centroid.y, 3951000.5);
  areas = ClassAreas(labels, g, 3.0f, 2.0);
  ASSERT_TRUE(areas.ok());
  EXPECT_EQ(areas->size(), 1u);
  EXPECT_FALSE(ClassAreas(Layer(5, 8), g, 3.0f, 1.0).ok());
}

}  // namespace
}  // namespace digmap::surface
