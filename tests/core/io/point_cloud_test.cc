// Point-cloud ingest: PCD / PLY / LAS files written here, rasterized on the site grid.
#include "core/io/point_cloud.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace digmap::io {
namespace {

namespace fs = std::filesystem;

SiteGrid Site() {
  SiteGrid g;
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.cell_size = 0.25;
  g.rows = 8;
  g.cols = 8;
  return g;
}

// Points: three in cell (0, 0) (north-west), one in cell (7, 7), one outside the grid.
std::vector<Point3d> TestPoints() {
  const SiteGrid g = Site();
  const double top = g.origin_y + 2.0;
  return {{g.origin_x + 0.1, top - 0.1, 5.0},
          {g.origin_x + 0.2, top - 0.2, 7.0},
          {g.origin_x + 0.05, top - 0.05, 6.0},
          {g.origin_x + 1.9, g.origin_y + 0.1, 1.5},
          {g.origin_x - 3.0, g.origin_y, 9.0}};
}

void ExpectTestRaster(const PointCloudRaster& pc) {
  EXPECT_EQ(pc.points_read, 5);
  EXPECT_EQ(pc.points_on_grid, 4);
  const LayeredRaster& r = pc.raster;
  EXPECT_FLOAT_EQ(r.at(layers::kMax).at(0, 0), 7.0f);
  EXPECT_FLOAT_EQ(r.at(layers::kMin).at(0, 0), 5.0f);
  EXPECT_NEAR(r.at(layers::kMean).at(0, 0), 6.0f, 1e-4);
  EXPECT_FLOAT_EQ(r.at(layers::kCount).at(0, 0), 3.0f);
  EXPECT_FLOAT_EQ(r.at(layers::kMax).at(7, 7), 1.5f);
  EXPECT_FLOAT_EQ(r.at(layers::kCount).at(3, 3), 0.0f);
  EXPECT_TRUE(std::isnan(r.at(layers::kMax).at(3, 3)));
}

class PointCloudTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("digmap_pc_test_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& n) const { return (dir_ / n).string(); }

  std::string WritePcd(const std::vector<Point3d>& pts) {
    std::ofstream f(Path("c.pcd"));
    f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\n"
      << "WIDTH " << pts.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << pts.size()
      << "\nDATA ascii\n"
      << std::setprecision(12);
    for (const auto& p : pts) f << p.x << " " << p.y << " " << p.z << "\n";
    return Path("c.pcd");
  }
  std::string WritePly(const std::vector<Point3d>& pts) {
    std::ofstream f(Path("c.ply"));
    f << "ply\nformat ascii 1.0\nelement vertex " << pts.size()
      << "\nproperty double x\nproperty double y\nproperty double z\nend_header\n"
      << std::setprecision(12);
    for (const auto& p : pts) f << p.x << " " << p.y << " " << p.z << "\n";
    return Path("c.ply");
  }

  // A LAS file (version 1.minor, point format `format`), scale 1 mm, offset at the site.
  static std::vector<std::uint8_t> LasBytes(const std::vector<Point3d>& pts, int minor, int format,
                                            int record_len) {
    const int header = minor == 4 ? 375 : (minor == 3 ? 235 : 227);
    std::vector<std::uint8_t> b(static_cast<std::size_t>(header) + pts.size() * record_len, 0);
    auto put = [&](std::size_t off, auto v) { std::memcpy(b.data() + off, &v, sizeof(v)); };
    std::memcpy(b.data(), "LASF", 4);
    b[24] = 1;
    b[25] = static_cast<std::uint8_t>(minor);
    put(94, static_cast<std::uint16_t>(header));
    put(96, static_cast<std::uint32_t>(header));
    put(100, static_cast<std::uint32_t>(0));
    b[104] = static_cast<std::uint8_t>(format);
    put(105, static_cast<std::uint16_t>(record_len));
    put(107, static_cast<std::uint32_t>(format >= 6 ? 0 : pts.size()));
    const double scale = 0.001, ox = 381000.0, oy = 3951000.0, oz = 0.0;
    put(131, scale);
    put(139, scale);
    put(147, scale);
    put(155, ox);
    put(163, oy);
    put(171, oz);
    if (minor == 4) put(247, static_cast<std::uint64_t>(pts.size()));
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const std::size_t off = header + i * record_len;
      put(off, static_cast<std::int32_t>(std::llround((pts[i].x - ox) / scale)));
      put(off + 4, static_cast<std::int32_t>(std::llround((pts[i].y - oy) / scale)));
      put(off + 8, static_cast<std::int32_t>(std::llround((pts[i].z - oz) / scale)));
    }
    return b;
  }
  std::string WriteBytes(const std::string& name, const std::vector<std::uint8_t>& b) {
    std::ofstream f(Path(name), std::ios::binary);
    f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
    return Path(name);
  }
  static std::vector<std::uint8_t> FileBytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(f), {});
  }

  fs::path dir_;
};

TEST_F(PointCloudTest, RasterizesPointsIntoMaxMinMeanCount) {
  auto pc = RasterizePoints(TestPoints(), Site());
  ASSERT_TRUE(pc.ok()) << pc.status();
  ExpectTestRaster(*pc);
  const std::vector<Point3d> outside = {{0, 0, 0}};
  EXPECT_EQ(RasterizePoints(outside, Site()).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(PointCloudTest, ReadsPcdWithDoubleWorldCoordinates) {
  const std::string path = WritePcd(TestPoints());
  auto pc = ReadPointCloud(path, Site());
  ASSERT_TRUE(pc.ok()) << pc.status();
  ExpectTestRaster(*pc);
  auto pts = LoadPointCloud(path, PointCloudFormat::kPcd);
  ASSERT_TRUE(pts.ok());
  EXPECT_DOUBLE_EQ((*pts)[0].x, TestPoints()[0].x);  // float64 kept
  auto mem = ReadPointCloudFromBuffer(FileBytes(path), PointCloudFormat::kPcd, Site());
  ASSERT_TRUE(mem.ok()) << mem.status();
  ExpectTestRaster(*mem);
  PointCloudOptions few;
  few.max_points = 3;
  EXPECT_EQ(ReadPointCloud(path, Site(), few).status().code(),
            absl::StatusCode::kResourceExhausted);
}

TEST_F(PointCloudTest, ReadsPly) {
  const std::string path = WritePly(TestPoints());
  auto pc = ReadPointCloud(path, Site());
  ASSERT_TRUE(pc.ok()) << pc.status();
  ExpectTestRaster(*pc);
}

TEST_F(PointCloudTest, ReadsLas12And14) {
  for (auto [minor, format, len] :
       {std::tuple{2, 0, 20}, std::tuple{2, 3, 40}, std::tuple{3, 1, 28}, std::tuple{4, 6, 30},
        std::tuple{4, 1, 28}}) {
    SCOPED_TRACE(testing::Message() << "1." << minor << " format " << format);
    const auto bytes = LasBytes(TestPoints(), minor, format, len);
    const std::string path = WriteBytes("c.las", bytes);
    auto pc = ReadPointCloud(path, Site());
    ASSERT_TRUE(pc.ok()) << pc.status();
    ExpectTestRaster(*pc);
    auto mem = ReadPointCloudFromBuffer(bytes, PointCloudFormat::kLas, Site());
    ASSERT_TRUE(mem.ok()) << mem.status();
    ExpectTestRaster(*mem);
  }
}

TEST_F(PointCloudTest, RejectsBadLas) {
  auto bytes = LasBytes(TestPoints(), 2, 0, 20);
  auto laz = bytes;
  laz[104] |= 0x80;
  EXPECT_EQ(ReadPointCloudFromBuffer(laz, PointCloudFormat::kLas, Site()).status().code(),
            absl::StatusCode::kUnimplemented);
  auto truncated = bytes;
  truncated.resize(truncated.size() - 7);
  EXPECT_EQ(ReadPointCloudFromBuffer(truncated, PointCloudFormat::kLas, Site()).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto v10 = bytes;
  v10[25] = 0;
  EXPECT_EQ(ReadPointCloudFromBuffer(v10, PointCloudFormat::kLas, Site()).status().code(),
            absl::StatusCode::kUnimplemented);
  auto short_rec = LasBytes(TestPoints(), 2, 3, 20);  // format 3 needs 34 bytes
  EXPECT_EQ(ReadPointCloudFromBuffer(short_rec, PointCloudFormat::kLas, Site()).status().code(),
            absl::StatusCode::kInvalidArgument);
  const std::vector<std::uint8_t> junk(300, 7);
  EXPECT_EQ(ReadPointCloudFromBuffer(junk, PointCloudFormat::kLas, Site()).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadPointCloudFromBuffer({}, PointCloudFormat::kLas, Site()).status().code(),
            absl::StatusCode::kInvalidArgument);
  PointCloudOptions few;
  few.max_points = 2;
  EXPECT_EQ(ReadPointCloudFromBuffer(bytes, PointCloudFormat::kLas, Site(), few).status().code(),
            absl::StatusCode::kResourceExhausted);
}

TEST_F(PointCloudTest, FormatsAndMissingFiles) {
  EXPECT_EQ(*PointCloudFormatFromPath("a/B.PCD"), PointCloudFormat::kPcd);
  EXPECT_EQ(*PointCloudFormatFromPath("x.las"), PointCloudFormat::kLas);
  EXPECT_EQ(PointCloudFormatFromPath("x.laz").status().code(), absl::StatusCode::kUnimplemented);
  EXPECT_EQ(PointCloudFormatFromPath("x.txt").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadPointCloud(Path("none.pcd"), Site()).status().code(), absl::StatusCode::kNotFound);
  { std::ofstream(Path("bad.pcd")) << "garbage\n"; }
  EXPECT_EQ(ReadPointCloud(Path("bad.pcd"), Site()).status().code(),
            absl::StatusCode::kInvalidArgument);
  { std::ofstream(Path("empty.ply")); }
  EXPECT_EQ(ReadPointCloud(Path("empty.ply"), Site()).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace digmap::io
