// Point clouds from untrusted uploads: declared counts checked before allocating, the
// cloud's CRS, coverage, LAZ and cancellation.
#include <malloc.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/export/point_cloud_writer.h"
#include "core/io/point_cloud.h"
#include "gtest/gtest.h"

namespace digmap::io {
namespace {

std::vector<std::uint8_t> Bytes(const std::string& s) { return {s.begin(), s.end()}; }
std::string Message(const absl::Status& st) { return std::string(st.message()); }

SiteGrid UtmSite() {
  SiteGrid g;
  g.crs = "EPSG:32633";
  g.origin_x = 500000.0;
  g.origin_y = 4995000.0;
  g.cell_size = 0.5;
  g.rows = 100;
  g.cols = 100;
  return g;
}

// The case: 166 bytes of PCD header claiming 1e8 points.
TEST(PointCloudLimitsTest, HugeDeclaredCountsFailFastAndSmall) {
  const std::string pcd =
      "# digmap!\n# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 "
      "4\n"
      "TYPE F F F\nCOUNT 1 1 1\nWIDTH 100000000\nHEIGHT 1\nPOINTS 100000000\nDATA binary\n";
  const std::string ascii_pcd = pcd.substr(0, pcd.size() - 7) + "ascii\n0 0 0\n";
  const std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 100000000\n"
      "property float x\nproperty float y\nproperty float z\nend_header\n";
  const std::string ascii_ply =
      "ply\nformat ascii 1.0\nelement vertex 100000000\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n1 2 3\n";
  const SiteGrid small = [] {
    SiteGrid g = UtmSite();
    g.rows = g.cols = 8;
    return g;
  }();
  struct Case {
    std::string bytes;
    PointCloudFormat format;
  };
  for (const Case& c :
       {Case{pcd, PointCloudFormat::kPcd}, Case{ascii_pcd, PointCloudFormat::kPcd},
        Case{ply, PointCloudFormat::kPly}, Case{ascii_ply, PointCloudFormat::kPly}}) {
    const auto bytes = Bytes(c.bytes);
    absl::Status st;
    std::int64_t grew = 0;
    const auto t0 = std::chrono::steady_clock::now();
    {
      const std::int64_t before = static_cast<std::int64_t>(mallinfo2().uordblks);
      auto r = ReadPointCloudFromBuffer(bytes, c.format, small);
      grew = static_cast<std::int64_t>(mallinfo2().hblkhd) +
             static_cast<std::int64_t>(mallinfo2().uordblks) - before;
      st = r.status();
    }
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
    EXPECT_NE(Message(st).find("100000000"), std::string::npos) << st;
    EXPECT_LT(grew, 256 << 10) << c.bytes;  // no buffer for the declared points
    EXPECT_LT(us, 20000.0) << c.bytes;
  }
  EXPECT_EQ(pcd.size(), 166u);
  // A LAS header claiming 2^32-1 records in 300 bytes.
  std::vector<std::uint8_t> las(300, 0);
  std::memcpy(las.data(), "LASF", 4);
  las[24] = 1;
  las[25] = 2;
  const std::uint16_t hs = 227, rl = 20;
  const std::uint32_t off = 227, n = 0xffffffffu;
  std::memcpy(&las[94], &hs, 2);
  std::memcpy(&las[96], &off, 4);
  std::memcpy(&las[105], &rl, 2);
  std::memcpy(&las[107], &n, 4);
  const double scale = 0.001;
  for (int k = 0; k < 3; ++k) std::memcpy(&las[131 + 8 * k], &scale, 8);
  auto st = ReadPointCloudFromBuffer(las, PointCloudFormat::kLas, small).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  EXPECT_NE(Message(st).find("truncated"), std::string::npos) << st;
}

std::vector<Point3d> LonLatGrid(double lon0, double lat0) {
  std::vector<Point3d> pts;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) pts.push_back({lon0 + i * 2e-5, lat0 + j * 2e-5, 100.0 + i});
  return pts;
}

std::string AsciiPcd(const std::vector<Point3d>& pts) {
  std::string s =
      absl::StrCat("VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\n", "WIDTH ",
                   pts.size(), "\nHEIGHT 1\nPOINTS ", pts.size(), "\nDATA ascii\n");
  for (const auto& p : pts) absl::StrAppend(&s, absl::StrFormat("%.9f %.9f %.3f\n", p.x, p.y, p.z));
  return s;
}

// A PCD in lon/lat: refused without a CRS (saying so), read with one.
TEST(PointCloudLimitsTest, CloudCrsOptionAndPlausibility) {
  const SiteGrid site = UtmSite();  // 50 m x 50 m at lon 15, lat ~45.1
  const auto pcd = Bytes(AsciiPcd(LonLatGrid(15.00001, 45.10845)));
  auto st = ReadPointCloudFromBuffer(pcd, PointCloudFormat::kPcd, site).status();
  ASSERT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(Message(st).find("no finite point on the site grid"), std::string::npos) << st;
  EXPECT_NE(Message(st).find("longitude/latitude"), std::string::npos) << st;
  EXPECT_NE(Message(st).find("names no CRS"), std::string::npos) << st;
  PointCloudOptions lonlat;
  lonlat.crs = "EPSG:4326";
  auto pc = ReadPointCloudFromBuffer(pcd, PointCloudFormat::kPcd, site, lonlat);
  ASSERT_TRUE(pc.ok()) << pc.status();
  EXPECT_EQ(pc->source_crs, "EPSG:4326");
  EXPECT_GT(pc->points_on_grid, 100);
  lonlat.crs = "EPSG:99999";
  EXPECT_EQ(ReadPointCloudFromBuffer(pcd, PointCloudFormat::kPcd, site, lonlat).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// PLY and LAS name their CRS (digmap's exporter writes it); a cloud in another UTM-like CRS
// is transformed onto the site.
TEST(PointCloudLimitsTest, FileCrsIsRead) {
  const SiteGrid site = UtmSite();
  exporting::PointCloud cloud;
  cloud.crs = "EPSG:4326";
  for (const Point3d& p : LonLatGrid(15.00001, 45.10845)) {
    cloud.x.push_back(p.x);
    cloud.y.push_back(p.y);
    cloud.z.push_back(static_cast<float>(p.z));
  }
  const std::string dir = ::testing::TempDir();
  ASSERT_TRUE(exporting::WritePly(cloud, dir + "/lonlat.ply").ok());
  auto ply = ReadPointCloud(dir + "/lonlat.ply", site);
  ASSERT_TRUE(ply.ok()) << ply.status();
  EXPECT_EQ(ply->source_crs, "EPSG:4326");
  // LAS with a GeoKey directory naming EPSG:32633, read onto a site in ETRS89 / UTM 33N.
  exporting::PointCloud utm;
  utm.crs = "EPSG:32633";
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) {
      utm.x.push_back(500000.5 + i);
      utm.y.push_back(4995000.5 + j);
      utm.z.push_back(3.0f);
    }
  ASSERT_TRUE(exporting::WriteLas(utm, dir + "/utm.las").ok());
  SiteGrid etrs = site;
  etrs.crs = "EPSG:25833";
  auto las = ReadPointCloud(dir + "/utm.las", etrs);
  ASSERT_TRUE(las.ok()) << las.status();
  EXPECT_EQ(las->source_crs, "EPSG:32633");
  EXPECT_EQ(las->points_on_grid, 1600);
  auto same = ReadPointCloud(dir + "/utm.las", site);
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_EQ(same->source_crs, "");  // the site's own: nothing transformed
}

// Found by fuzzing: a LAS whose projected-CRS GeoKey names a vertical CRS (EPSG:5614) sent
// PROJ searching seconds for a transformation; such a CRS is refused before any search.
TEST(PointCloudLimitsTest, NonHorizontalFileCrsIsRefusedAtOnce) {
  exporting::PointCloud cloud;
  cloud.crs = "EPSG:5614";
  for (int i = 0; i < 100; ++i) {
    cloud.x.push_back(500000.5 + i % 10 * 5);
    cloud.y.push_back(4995000.5 + i / 10 * 5);
    cloud.z.push_back(1.0f);
  }
  const std::string path = ::testing::TempDir() + "/vertical.las";
  ASSERT_TRUE(exporting::WriteLas(cloud, path).ok());
  const auto t0 = std::chrono::steady_clock::now();
  auto st = ReadPointCloud(path, UtmSite()).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition) << st;
  EXPECT_NE(Message(st).find("EPSG:5614 is neither projected nor geographic"), std::string::npos)
      << st;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
}

TEST(PointCloudLimitsTest, TooLittleCoverageIsRefused) {
  const SiteGrid site = UtmSite();
  std::vector<Point3d> corner;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) corner.push_back({500000.1 + i * 0.5, 4995000.1 + j * 0.5, 1.0});
  auto st = ReadPointCloudFromBuffer(Bytes(AsciiPcd(corner)), PointCloudFormat::kPcd, site);
  ASSERT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(Message(st.status()).find("covers 0.81% of the site"), std::string::npos)
      << st.status();
  PointCloudOptions any;
  any.min_site_coverage = 0;
  EXPECT_TRUE(
      ReadPointCloudFromBuffer(Bytes(AsciiPcd(corner)), PointCloudFormat::kPcd, site, any).ok());
}

TEST(PointCloudLimitsTest, LazSaysWhatToConvertWith) {
  auto fmt = PointCloudFormatFromPath("flight.LAZ");
  EXPECT_EQ(fmt.status().code(), absl::StatusCode::kUnimplemented);
  EXPECT_NE(Message(fmt.status()).find("pdal translate"), std::string::npos);
  EXPECT_NE(Message(fmt.status()).find("Debian 12"), std::string::npos);
}

TEST(PointCloudLimitsTest, CancelStopsReading) {
  std::vector<Point3d> pts;
  for (int i = 0; i < 10000; ++i)
    pts.push_back({500000.0 + i % 100 * 0.5, 4995000.0 + i / 100 * 0.5, 1});
  CancelToken cancel;
  cancel.Cancel();
  EXPECT_EQ(
      ReadPointCloudFromBuffer(Bytes(AsciiPcd(pts)), PointCloudFormat::kPcd, UtmSite(), {}, cancel)
          .status()
          .code(),
      absl::StatusCode::kCancelled);
  EXPECT_EQ(RasterizePoints(pts, UtmSite(), {}, cancel).status().code(),
            absl::StatusCode::kCancelled);
}

TEST(PointCloudLimitsTest, MalformedHeadersAreNamed) {
  const SiteGrid site = UtmSite();
  for (const char* bad : {
           "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n",
           "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 "
           "3\n",
           "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 1\nDATA ascii\n1 2 "
           "3\n",
           "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA lzma\n",
           "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n",
       }) {
    auto st = ReadPointCloudFromBuffer(Bytes(bad), PointCloudFormat::kPcd, site).status();
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(Message(st).find("PCD upload"), std::string::npos) << st;
  }
  for (const char* bad : {
           "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
           "ply\nformat binary_middle_endian 1.0\nelement vertex 1\nend_header\n",
           "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n",
           "ply\nformat ascii 1.0\nelement face 5\nproperty list uchar int v\nelement vertex 1\n"
           "property float x\nproperty float y\nproperty float z\nend_header\n3 1 2 3\n",
       }) {
    auto st = ReadPointCloudFromBuffer(Bytes(bad), PointCloudFormat::kPly, site).status();
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << bad;
  }
}

}  // namespace
}  // namespace digmap::io
