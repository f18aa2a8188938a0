// Tests for the layered raster.
#include "core/grid/raster.h"

#include <gtest/gtest.h>

namespace digmap {
namespace {

SiteGrid SmallGrid() {
  SiteGrid g;
  g.origin_x = 500000.0;
  g.origin_y = 4000000.0;
  g.rows = 4;
  g.cols = 5;
  return g;
}

TEST(LayeredRasterTest, AddGetRemove) {
  LayeredRaster r(SmallGrid());
  Layer& e = r.Add(layers::kElevation, 1.5f);
  EXPECT_EQ(e.rows(), 4);
  EXPECT_EQ(e.cols(), 5);
  EXPECT_TRUE(r.Has("elevation"));
  auto got = r.Get("elevation");
  ASSERT_TRUE(got.ok());
  EXPECT_FLOAT_EQ((*got)->at(3, 4), 1.5f);
  EXPECT_EQ(r.Get("ground").status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(r.Remove("elevation"));
  EXPECT_FALSE(r.Remove("elevation"));
  EXPECT_TRUE(r.LayerNames().empty());
}

TEST(LayeredRasterTest, RejectsWrongSizedLayer) {
  LayeredRaster r(SmallGrid());
  EXPECT_EQ(r.Add("x", Layer(4, 4)).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(r.Add("x", Layer(4, 5, 0.0f)).ok());
}

TEST(LayeredRasterTest, CopyIsDeep) {
  LayeredRaster a(SmallGrid());
  a.Add("h", 0.0f);
  LayeredRaster b = a;
  b.at("h").at(0, 0) = 9.0f;
  EXPECT_FLOAT_EQ(a.at("h").at(0, 0), 0.0f);
  EXPECT_EQ(b.LayerNames(), std::vector<std::string>{"h"});
}

}  // namespace
}  // namespace digmap
