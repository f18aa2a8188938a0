// Real-world inputs through the real digmapd (issues 15 and 17): Int16 centimetre and scaled
// DEMs, point clouds with and without a CRS, an RGBA orthophoto, and uploads that must be
// refused quickly and clearly.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/export/geotiff_writer.h"
#include "core/export/point_cloud_writer.h"
#include "core/sim/site_simulator.h"
#include "cpl_vsi.h"
#include "gdal.h"
#include "ogr_srs_api.h"
#include "tests/server/daemon_process.h"

namespace digmap::server {
namespace {

const sim::DayFlight& Day() {
  static const sim::DayFlight* day = [] {
    auto cfg = sim::SimConfig::Tiny();
    cfg.with_ortho = true;
    auto s = sim::SiteSimulator::Create(cfg);
    return new sim::DayFlight(*s->Day(0));
  }();
  return *day;
}

std::string MemBytes(const std::string& name) {
  vsi_l_offset size = 0;
  GByte* data = VSIGetMemFileBuffer(name.c_str(), &size, FALSE);
  std::string out(reinterpret_cast<const char*>(data), size);
  VSIUnlink(name.c_str());
  return out;
}

// A GeoTIFF in GDAL's memory on the simulated grid, georeferenced, `bands` of `type`.
GDALDatasetH CreateOnGrid(const std::string& name, int bands, GDALDataType type,
                          const char* option = nullptr) {
  GDALAllRegister();
  const SiteGrid& g = Day().dem.grid();
  const char* co[] = {option, nullptr};
  GDALDatasetH ds = GDALCreate(GDALGetDriverByName("GTiff"), name.c_str(), g.cols, g.rows, bands,
                               type, const_cast<char**>(co));
  std::array<double, 6> gt = g.GeoTransform();
  GDALSetGeoTransform(ds, gt.data());
  OGRSpatialReferenceH srs = OSRNewSpatialReference(nullptr);
  OSRSetFromUserInput(srs, g.crs.c_str());
  GDALSetSpatialRef(ds, srs);
  OSRDestroySpatialReference(srs);
  return ds;
}

// The day's DEM as Int16: value = round(height / step); `unit` and `scale` declared.
std::string IntegerDem(double step, const std::string& unit, double scale) {
  const LayeredRaster& dem = Day().dem;
  const SiteGrid& g = dem.grid();
  const auto names = dem.LayerNames();
  const std::string name = "/vsimem/inputs_e2e_int.tif";
  GDALDatasetH ds = CreateOnGrid(name, static_cast<int>(names.size()), GDT_Int16);
  for (std::size_t b = 0; b < names.size(); ++b) {
    GDALRasterBandH band = GDALGetRasterBand(ds, static_cast<int>(b) + 1);
    GDALSetDescription(band, names[b].c_str());
    GDALSetRasterNoDataValue(band, -32768);
    if (!unit.empty()) GDALSetRasterUnitType(band, unit.c_str());
    if (scale != 1.0) GDALSetRasterScale(band, scale);
    const Layer& l = dem.at(names[b]);
    std::vector<std::int16_t> v(static_cast<std::size_t>(g.num_cells()));
    for (std::size_t i = 0; i < v.size(); ++i) {
      const float h = l.data()[i];
      v[i] = std::isnan(h) ? -32768 : static_cast<std::int16_t>(std::lround(h / step));
    }
    EXPECT_EQ(GDALRasterIO(band, GF_Write, 0, 0, g.cols, g.rows, v.data(), g.cols, g.rows,
                           GDT_Int16, 0, 0),
              CE_None);
  }
  GDALClose(ds);
  return MemBytes(name);
}

// The day's orthophoto as RGBA, the western quarter transparent.
std::string RgbaOrtho() {
  const SiteGrid& g = Day().dem.grid();
  const auto& rgb = Day().ortho->rgb;
  const std::string name = "/vsimem/inputs_e2e_rgba.tif";
  GDALDatasetH ds = CreateOnGrid(name, 4, GDT_Byte, "ALPHA=YES");
  std::vector<std::uint8_t> plane(static_cast<std::size_t>(g.num_cells()));
  for (int b = 0; b < 4; ++b) {
    for (std::size_t i = 0; i < plane.size(); ++i)
      plane[i] = b < 3 ? rgb[3 * i + b] : (static_cast<int>(i % g.cols) < g.cols / 4 ? 0 : 255);
    GDALRasterBandH band = GDALGetRasterBand(ds, b + 1);
    GDALSetRasterColorInterpretation(
        band, b < 3 ? static_cast<GDALColorInterp>(GCI_RedBand + b) : GCI_AlphaBand);
    EXPECT_EQ(GDALRasterIO(band, GF_Write, 0, 0, g.cols, g.rows, plane.data(), g.cols, g.rows,
                           GDT_Byte, 0, 0),
              CE_None);
  }
  GDALClose(ds);
  return MemBytes(name);
}

std::string FileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class InputsE2eTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    daemon_ = new DaemonProcess(DIGMAPD_PATH);
    ASSERT_TRUE(daemon_->Start()) << daemon_->log();
    channel_ = new std::shared_ptr<grpc::Channel>(
        grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials()));
  }
  static void TearDownTestSuite() {
    delete channel_;
    delete daemon_;
  }

  // A fresh site on the simulated grid (each upload is a site's first flight).
  static std::int64_t NewSite(const std::string& name) {
    const SiteGrid& g = Day().dem.grid();
    auto req = SiteRequest(name, g, {g.origin_x + 1, g.origin_y + 1}, 0.0);
    v1::Site site;
    grpc::ClientContext ctx;
    auto st = v1::SiteService::NewStub(*channel_)->CreateSite(&ctx, req, &site);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return site.id();
  }
  static grpc::Status Upload(const std::string& site, const std::string& bytes,
                             v1::FlightFormat format, const std::string& crs = "",
                             const std::string& ortho = "",
                             v1::UploadFlightResponse* out = nullptr) {
    v1::UploadFlightResponse resp;
    auto st = UploadFile(*channel_, NewSite(site), bytes, "2026-04-01T10:00:00Z", &resp, ortho,
                         format, crs);
    if (out != nullptr) *out = resp;
    return st;
  }

  static DaemonProcess* daemon_;
  static std::shared_ptr<grpc::Channel>* channel_;
};
DaemonProcess* InputsE2eTest::daemon_ = nullptr;
std::shared_ptr<grpc::Channel>* InputsE2eTest::channel_ = nullptr;

TEST_F(InputsE2eTest, IntegerAndScaledDemsGiveTheFloatDetections) {
  auto f = exporting::EncodeDemGeoTiff(Day().dem);
  ASSERT_TRUE(f.ok());
  v1::UploadFlightResponse base, cm, scaled;
  auto st =
      Upload("float", std::string(f->begin(), f->end()), v1::FLIGHT_FORMAT_GEOTIFF, "", "", &base);
  ASSERT_TRUE(st.ok()) << st.error_message();
  st = Upload("int16-cm", IntegerDem(0.01, "cm", 1.0), v1::FLIGHT_FORMAT_GEOTIFF, "", "", &cm);
  ASSERT_TRUE(st.ok()) << st.error_message();
  st = Upload("int16-scaled", IntegerDem(0.01, "", 0.01), v1::FLIGHT_FORMAT_GEOTIFF, "", "",
              &scaled);
  ASSERT_TRUE(st.ok()) << st.error_message();
  const auto n = base.flight().num_detections();
  EXPECT_GT(n, 0);
  for (const auto* r : {&cm, &scaled}) {
    EXPECT_EQ(r->flight().state(), v1::FLIGHT_STATE_READY);
    EXPECT_NEAR(r->flight().num_detections(), n, std::max<double>(2, 0.2 * n));
  }
}

TEST_F(InputsE2eTest, ImplausibleDemsAreRefusedQuickly) {
  const auto t0 = std::chrono::steady_clock::now();
  auto st = Upload("int16-no-unit", IntegerDem(0.01, "", 1.0), v1::FLIGHT_FORMAT_GEOTIFF);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("implausible heights"), std::string::npos)
      << st.error_message();
  EXPECT_NE(st.error_message().find("gdal_edit.py -units cm"), std::string::npos);
  EXPECT_LT(s, 10.0);
  st = Upload("int16-metres", IntegerDem(1.0, "m", 1.0), v1::FLIGHT_FORMAT_GEOTIFF);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  // A VRT naming /etc/passwd.
  st = Upload("vrt",
              "<VRTDataset rasterXSize=\"4\" rasterYSize=\"4\"><VRTRasterBand dataType=\"Byte\" "
              "band=\"1\" subClass=\"VRTRawRasterBand\"><SourceFilename>/etc/passwd"
              "</SourceFilename></VRTRasterBand></VRTDataset>",
              v1::FLIGHT_FORMAT_GEOTIFF);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message().find("/etc"), std::string::npos) << st.error_message();
  // A bad upload CRS is named before anything is read.
  st = Upload("bad-crs", "x", v1::FLIGHT_FORMAT_PCD, "EPSG:99999");
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(InputsE2eTest, PointCloudsAndTheirCrs) {
  const std::string dir = ::testing::TempDir();
  exporting::PointCloud cloud = exporting::PointCloudFromDem(Day().dem, nullptr, {});
  cloud.crs = Day().dem.grid().crs;
  ASSERT_TRUE(exporting::WritePly(cloud, dir + "/inputs_e2e.ply").ok());
  v1::UploadFlightResponse ply;
  auto st = Upload("ply", FileBytes(dir + "/inputs_e2e.ply"), v1::FLIGHT_FORMAT_PLY, "", "", &ply);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(ply.flight().state(), v1::FLIGHT_STATE_READY);
  // The same points as longitude/latitude in a PCD (which names no CRS).
  OGRSpatialReferenceH site = OSRNewSpatialReference(nullptr),
                       wgs = OSRNewSpatialReference(nullptr);
  OSRSetFromUserInput(site, cloud.crs.c_str());
  OSRSetFromUserInput(wgs, "EPSG:4326");
  OSRSetAxisMappingStrategy(site, OAMS_TRADITIONAL_GIS_ORDER);
  OSRSetAxisMappingStrategy(wgs, OAMS_TRADITIONAL_GIS_ORDER);
  OGRCoordinateTransformationH ct = OCTNewCoordinateTransformation(site, wgs);
  std::vector<double> x = cloud.x, y = cloud.y;
  ASSERT_TRUE(OCTTransform(ct, static_cast<int>(x.size()), x.data(), y.data(), nullptr));
  OCTDestroyCoordinateTransformation(ct);
  OSRDestroySpatialReference(site);
  OSRDestroySpatialReference(wgs);
  std::string pcd =
      absl::StrCat("VERSION 0.7\nFIELDS x y z\nSIZE 8 8 4\nTYPE F F F\nCOUNT 1 1 1\n", "WIDTH ",
                   x.size(), "\nHEIGHT 1\nPOINTS ", x.size(), "\nDATA ascii\n");
  for (std::size_t i = 0; i < x.size(); ++i)
    absl::StrAppend(&pcd, absl::StrFormat("%.10f %.10f %.4f\n", x[i], y[i], cloud.z[i]));
  st = Upload("pcd-no-crs", pcd, v1::FLIGHT_FORMAT_PCD);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("longitude/latitude"), std::string::npos) << st.error_message();
  v1::UploadFlightResponse lonlat;
  st = Upload("pcd-lonlat", pcd, v1::FLIGHT_FORMAT_PCD, "EPSG:4326", "", &lonlat);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_NEAR(lonlat.flight().num_detections(), ply.flight().num_detections(),
              std::max<double>(2, 0.2 * ply.flight().num_detections()));
}

TEST_F(InputsE2eTest, RgbaOrthophotoIsAccepted) {
  auto f = exporting::EncodeDemGeoTiff(Day().dem);
  ASSERT_TRUE(f.ok());
  v1::UploadFlightResponse resp;
  auto st = Upload("rgba", std::string(f->begin(), f->end()), v1::FLIGHT_FORMAT_GEOTIFF, "",
                   RgbaOrtho(), &resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(resp.flight().state(), v1::FLIGHT_STATE_READY);
}

}  // namespace
}  // namespace digmap::server
