// PLY and LAS writers, checked by parsing the files back.
#include "core/export/point_cloud_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "core/sim/site_simulator.h"

namespace digmap::exporting {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

template <typename T>
T Get(const std::string& s, std::size_t off) {
  T v;
  std::memcpy(&v, s.data() + off, sizeof(T));
  return v;
}

const sim::DayFlight& TinyDay() {
  static const sim::DayFlight* f = [] {
    sim::SimConfig c = sim::SimConfig::Tiny();
    c.with_ortho = true;
    return new sim::DayFlight(*sim::SiteSimulator::Create(c)->Day(0));
  }();
  return *f;
}

TEST(PointCloudTest, OnePointPerHeightValue) {
  const sim::DayFlight& f = TinyDay();
  const PointCloud cloud = PointCloudFromDem(f.dem, &f.truth.labels, f.ortho->rgb, 7);
  const Layer& mx = f.dem.at("max");
  const Layer& mn = f.dem.at("min");
  std::size_t expect = 0;
  for (int r = 0; r < mx.rows(); ++r)
    for (int c = 0; c < mx.cols(); ++c)
      if (!std::isnan(mx.at(r, c))) expect += (r % 2 == 0) ? 3 : 1;
  EXPECT_EQ(cloud.size(), expect);
  EXPECT_EQ(cloud.rgb.size(), 3 * expect);
  EXPECT_EQ(cloud.label.size(), expect);
  // Rasterizing back gives the max and min layers exactly.
  const SiteGrid& g = f.dem.grid();
  Layer rmax(g.rows, g.cols, kMissing), rmin(g.rows, g.cols, kMissing);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto cell = g.CellAt({cloud.x[i], cloud.y[i]});
    ASSERT_TRUE(cell.has_value());
    float& a = rmax.at(*cell);
    float& b = rmin.at(*cell);
    a = std::isnan(a) ? cloud.z[i] : std::max(a, cloud.z[i]);
    b = std::isnan(b) ? cloud.z[i] : std::min(b, cloud.z[i]);
  }
  EXPECT_TRUE(rmax == mx);
  EXPECT_TRUE(rmin == mn);
}

PointCloud Small() {
  PointCloud c;
  c.crs = "EPSG:6691";
  c.x = {381000.125, 381010.5, 381020.875};
  c.y = {3951000.25, 3951005.5, 3951039.75};
  c.z = {30.5f, 33.25f, 29.0f};
  c.rgb = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  c.label = {255, 2, 6};
  return c;
}

TEST(PlyWriterTest, BinaryHeaderAndValues) {
  const PointCloud c = Small();
  const std::string path = testing::TempDir() + "/c.ply";
  ASSERT_TRUE(WritePly(c, path).ok());
  const std::string s = ReadFile(path);
  const std::size_t end = s.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  const std::string header = s.substr(0, end);
  EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(header.find("element vertex 3"), std::string::npos);
  EXPECT_NE(header.find("comment crs EPSG:6691"), std::string::npos);
  EXPECT_NE(header.find("property double x"), std::string::npos);
  const std::size_t body = end + 11;
  ASSERT_EQ(s.size() - body, 3u * 24u);
  EXPECT_EQ(Get<double>(s, body + 24), 381010.5);
  EXPECT_EQ(Get<double>(s, body + 24 + 8), 3951005.5);
  EXPECT_EQ(Get<float>(s, body + 24 + 16), 33.25f);
  EXPECT_EQ(static_cast<int>(static_cast<unsigned char>(s[body + 24 + 20])), 4);
  EXPECT_EQ(static_cast<int>(static_cast<unsigned char>(s[body + 24 + 23])), 2);
}

TEST(PlyWriterTest, AsciiLines) {
  const std::string path = testing::TempDir() + "/c_ascii.ply";
  ASSERT_TRUE(WritePly(Small(), path, PlyFormat::kAscii).ok());
  const std::string s = ReadFile(path);
  EXPECT_NE(s.find("format ascii 1.0"), std::string::npos);
  EXPECT_NE(s.find("381020.8750 3951039.7500 29.0000 7 8 9 6\n"), std::string::npos);
}

TEST(LasWriterTest, HeaderVlrAndPoints) {
  const PointCloud c = Small();
  const std::string path = testing::TempDir() + "/c.las";
  LasOptions opt;
  opt.point_format = 1;
  opt.gps_time = 12.5;
  ASSERT_TRUE(WriteLas(c, path, opt).ok());
  const std::string s = ReadFile(path);
  ASSERT_GE(s.size(), 227u);
  EXPECT_EQ(s.substr(0, 4), "LASF");
  EXPECT_EQ(s[24], 1);
  EXPECT_EQ(s[25], 2);
  EXPECT_EQ(Get<std::uint16_t>(s, 94), 227);
  const std::uint32_t offset = Get<std::uint32_t>(s, 96);
  EXPECT_EQ(Get<std::uint32_t>(s, 100), 1u);  // one VLR
  EXPECT_EQ(static_cast<int>(s[104]), 1);     // point format
  EXPECT_EQ(Get<std::uint16_t>(s, 105), 28);
  EXPECT_EQ(Get<std::uint32_t>(s, 107), 3u);
  EXPECT_EQ(Get<double>(s, 131), 0.001);
  const double ox = Get<double>(s, 155), oy = Get<double>(s, 163), oz = Get<double>(s, 171);
  EXPECT_EQ(ox, 381000.0);
  EXPECT_EQ(oy, 3951000.0);
  EXPECT_EQ(Get<double>(s, 179), 381020.875);  // max x
  EXPECT_EQ(Get<double>(s, 187), 381000.125);  // min x
  // VLR: LASF_Projection 34735 with ProjectedCSTypeGeoKey = 6691.
  EXPECT_EQ(s.substr(229, 15), "LASF_Projection");
  EXPECT_EQ(Get<std::uint16_t>(s, 245), 34735);
  const std::size_t keys = 227 + 54;
  EXPECT_EQ(Get<std::uint16_t>(s, keys + 6), 3);      // number of keys
  EXPECT_EQ(Get<std::uint16_t>(s, keys + 24), 3072);  // third key id
  EXPECT_EQ(Get<std::uint16_t>(s, keys + 30), 6691);  // its value
  ASSERT_EQ(s.size(), offset + 3u * 28u);
  const std::size_t p1 = offset + 28;
  EXPECT_NEAR(Get<std::int32_t>(s, p1) * 0.001 + ox, 381010.5, 1e-9);
  EXPECT_NEAR(Get<std::int32_t>(s, p1 + 4) * 0.001 + oy, 3951005.5, 1e-9);
  EXPECT_NEAR(Get<std::int32_t>(s, p1 + 8) * 0.001 + oz, 33.25, 1e-6);
  EXPECT_EQ(static_cast<int>(s[p1 + 15]), 1);      // classification: object
  EXPECT_EQ(static_cast<int>(s[p1 + 17]), 3);      // user data: label + 1
  EXPECT_EQ(static_cast<int>(s[offset + 15]), 2);  // first point: ground
  EXPECT_EQ(Get<double>(s, p1 + 20), 12.5);
}

TEST(LasWriterTest, FormatZeroAndValidation) {
  const std::string path = testing::TempDir() + "/c0.las";
  LasOptions opt;
  opt.point_format = 0;
  ASSERT_TRUE(WriteLas(Small(), path, opt).ok());
  const std::string s = ReadFile(path);
  EXPECT_EQ(Get<std::uint16_t>(s, 105), 20);
  EXPECT_EQ(s.size(), Get<std::uint32_t>(s, 96) + 3u * 20u);
  opt.point_format = 3;
  EXPECT_EQ(WriteLas(Small(), path, opt).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace digmap::exporting
