// Real-world GeoTIFF inputs: warps that leave uncovered cells NaN, coverage, scale/offset,
// vertical units and implausible heights, RGBA and palette orthophotos.
#include <cmath>
#include <string>
#include <vector>

#include "core/io/dem_reader.h"
#include "gtest/gtest.h"
#include "ogr_srs_api.h"
#include "tests/core/io/test_rasters.h"

namespace digmap::io {
namespace {

using testing::OnGrid;
using testing::TestSite;
using testing::TiffBytes;
using testing::TiffSpec;

std::string Message(const absl::Status& st) { return std::string(st.message()); }

// Half the site's width, shifted half a cell (so it is warped): the other half is NaN.
TEST(DemInputsTest, WarpLeavesUncoveredCellsNaN) {
  const SiteGrid site = TestSite(40, 40);
  TiffSpec spec;
  spec.rows = 40;
  spec.cols = 20;
  spec.bands = {std::vector<double>(800, 7.0)};
  spec.geotransform = {site.origin_x + 0.125, 0.25, 0, site.origin_y + 10.0, 0, -0.25};
  spec.srs = site.crs;
  auto dem = ReadDemFromBuffer(TiffBytes(spec), site);
  ASSERT_TRUE(dem.ok()) << dem.status();
  const Layer& e = dem->at(layers::kElevation);
  EXPECT_FLOAT_EQ(e.at(5, 5), 7.0f);
  for (int r = 0; r < 40; ++r) {
    for (int c = 22; c < 40; ++c) ASSERT_TRUE(std::isnan(e.at(r, c))) << r << "," << c;
  }
  EXPECT_EQ(e.CountValid(), 40 * 20);
}

// The case: a lon/lat file 60 km from the site became a flat 0 m DEM.
TEST(DemInputsTest, GeographicFileFarAwayIsRefused) {
  SiteGrid site;
  site.crs = "EPSG:32633";
  site.cell_size = 0.25;
  site.rows = 600;
  site.cols = 800;
  site.origin_x = 500000.0;  // lon 15 on the central meridian, lat ~45.1
  site.origin_y = 4995000.0;
  TiffSpec spec;
  spec.rows = spec.cols = 100;
  spec.bands = {std::vector<double>(100 * 100, 120.0)};
  const double lon0 = 15.77, lat1 = 45.13, step = 0.0003;  // ~60 km east
  spec.geotransform = {lon0, step, 0, lat1, 0, -step};
  spec.srs = "EPSG:4326";
  auto st = ReadDemFromBuffer(TiffBytes(spec), site);
  ASSERT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument) << st.status();
  EXPECT_NE(Message(st.status()).find("no valid height on the site grid"), std::string::npos);
  EXPECT_NE(Message(st.status()).find("km east of the site"), std::string::npos) << st.status();
  // The same file over the site is read and warped.
  double x = site.origin_x + 50, y = site.origin_y + 50;
  OGRSpatialReferenceH utm = OSRNewSpatialReference(nullptr), wgs = OSRNewSpatialReference(nullptr);
  OSRSetFromUserInput(utm, "EPSG:32633");
  OSRSetFromUserInput(wgs, "EPSG:4326");
  OSRSetAxisMappingStrategy(wgs, OAMS_TRADITIONAL_GIS_ORDER);
  OSRSetAxisMappingStrategy(utm, OAMS_TRADITIONAL_GIS_ORDER);
  OGRCoordinateTransformationH ct = OCTNewCoordinateTransformation(utm, wgs);
  ASSERT_TRUE(OCTTransform(ct, 1, &x, &y, nullptr));
  OCTDestroyCoordinateTransformation(ct);
  OSRDestroySpatialReference(utm);
  OSRDestroySpatialReference(wgs);
  spec.geotransform = {x, step, 0, y + 100 * step, 0, -step};
  auto ok = ReadDemFromBuffer(TiffBytes(spec), site);
  ASSERT_TRUE(ok.ok()) << ok.status();
  const Layer& e = ok->at(layers::kElevation);
  EXPECT_GT(e.CountValid(), site.num_cells() * 45 / 100);
  for (std::int64_t i = 0; i < site.num_cells(); ++i) {
    const float v = e.data()[i];
    ASSERT_TRUE(std::isnan(v) || v == 120.0f) << v;  // never 0
  }
}

TEST(DemInputsTest, TooLittleCoverageIsRefusedWithNumbers) {
  const SiteGrid site = TestSite(100, 100);
  TiffSpec spec = OnGrid(TestSite(20, 20), 4.0);  // 400 of 10,000 cells, north-west... south
  auto st = ReadDemFromBuffer(TiffBytes(spec), site);
  ASSERT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(Message(st.status()).find("covers 4.00% of the site (400 of 10000 cells"),
            std::string::npos)
      << st.status();
  EXPECT_NE(Message(st.status()).find("at least 10% required"), std::string::npos);
  DemReadOptions any;
  any.min_site_coverage = 0.0;
  auto dem = ReadDemFromBuffer(TiffBytes(spec), site, any);
  ASSERT_TRUE(dem.ok()) << dem.status();
  EXPECT_EQ(dem->at(layers::kElevation).CountValid(), 400);
  EXPECT_FLOAT_EQ(dem->at(layers::kElevation).at(99, 0), 4.0f);  // south-west corner
}

TEST(DemInputsTest, ScaleAndOffsetAreApplied) {
  const SiteGrid site = TestSite(10, 10);
  TiffSpec spec = OnGrid(site);
  spec.type = GDT_Int16;
  spec.nodata = -32768;
  for (int i = 0; i < 100; ++i) spec.bands[0][i] = 100 + i;  // centimetres above 50 m
  spec.bands[0][7] = -32768;
  spec.scale_offset = {{0.01, 50.0}};
  auto dem = ReadDemFromBuffer(TiffBytes(spec), site);
  ASSERT_TRUE(dem.ok()) << dem.status();
  const Layer& e = dem->at(layers::kElevation);
  EXPECT_FLOAT_EQ(e.at(0, 0), 51.0f);
  EXPECT_FLOAT_EQ(e.at(9, 9), 51.99f);
  EXPECT_TRUE(std::isnan(e.at(0, 7)));  // nodata compared before the scale
  // Float bands are scaled too; warped ones after the warp.
  TiffSpec f = OnGrid(site, 2.0);
  f.scale_offset = {{10.0, -5.0}};
  (*f.geotransform)[0] += 0.1;
  auto w = ReadDemFromBuffer(TiffBytes(f), site);
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_FLOAT_EQ(w->at(layers::kElevation).at(5, 5), 15.0f);
}

// Int16 centimetres: a ramp 40-60 m with small relief (the files).
TiffSpec CentimetreDem(const SiteGrid& site) {
  TiffSpec spec = OnGrid(site);
  spec.type = GDT_Int16;
  for (int r = 0; r < site.rows; ++r)
    for (int c = 0; c < site.cols; ++c)
      spec.bands[0][r * site.cols + c] = 4000 + 3 * c + 2 * r + ((r * 7 + c * 3) % 5);
  return spec;
}

TEST(DemInputsTest, IntegerDemsUseTheirDeclaredUnit) {
  const SiteGrid site = TestSite(80, 80);
  TiffSpec cm = CentimetreDem(site);
  cm.unit = "cm";
  auto dem = ReadDemFromBuffer(TiffBytes(cm), site);
  ASSERT_TRUE(dem.ok()) << dem.status();
  EXPECT_FLOAT_EQ(dem->at(layers::kElevation).at(0, 0), 40.0f);
  EXPECT_NEAR(dem->at(layers::kElevation).at(1, 1), 40.05f, 1e-4);  // 4005 cm
  // The same without a unit: refused in milliseconds, saying what the values look like.
  TiffSpec none = CentimetreDem(site);
  auto st = ReadDemFromBuffer(TiffBytes(none), site);
  ASSERT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string msg = Message(st.status());
  EXPECT_NE(msg.find("implausible heights"), std::string::npos) << msg;
  EXPECT_NE(msg.find("Int16 values 4000 to"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no unit declared"), std::string::npos) << msg;
  EXPECT_NE(msg.find("gdal_edit.py -units cm"), std::string::npos) << msg;
  // ... and accepted with the unit given by the caller.
  DemReadOptions given;
  given.height_unit = "centimetre";
  EXPECT_TRUE(ReadDemFromBuffer(TiffBytes(none), site, given).ok());
  // Millimetres in Int32.
  TiffSpec mm = CentimetreDem(site);
  mm.type = GDT_Int32;
  for (double& v : mm.bands[0]) v *= 10;
  mm.unit = "mm";
  auto m = ReadDemFromBuffer(TiffBytes(mm), site);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_FLOAT_EQ(m->at(layers::kElevation).at(0, 0), 40.0f);
  // An unknown unit is named.
  TiffSpec odd = CentimetreDem(site);
  odd.unit = "furlong";
  auto u = ReadDemFromBuffer(TiffBytes(odd), site);
  EXPECT_EQ(u.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(Message(u.status()).find("furlong"), std::string::npos);
}

// Whole metres on 1 m cells: no steep steps, but a 1 m step is coarser than any object.
TEST(DemInputsTest, IntegerMetresAreTooCoarse) {
  const SiteGrid site = TestSite(40, 40, 1.0);
  TiffSpec spec = OnGrid(site);
  spec.type = GDT_UInt16;
  for (int i = 0; i < 1600; ++i) spec.bands[0][i] = 40 + (i % 40) / 10;
  auto st = ReadDemFromBuffer(TiffBytes(spec), site);
  ASSERT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(Message(st.status()).find("steps of 1 m"), std::string::npos) << st.status();
  DemReadOptions off;
  off.height_check.enabled = false;
  EXPECT_TRUE(ReadDemFromBuffer(TiffBytes(spec), site, off).ok());
}

TEST(DemInputsTest, VerticalCrsUnitAndFeet) {
  SiteGrid site = TestSite(20, 20);
  site.crs = "EPSG:32633";
  TiffSpec spec = OnGrid(site, 100.0);
  spec.srs = "EPSG:32633+6360";  // + NAVD88 height (ftUS)
  auto dem = ReadDemFromBuffer(TiffBytes(spec), site);
  ASSERT_TRUE(dem.ok()) << dem.status();
  EXPECT_NEAR(dem->at(layers::kElevation).at(3, 3), 30.48006f, 1e-4);
  TiffSpec ft = OnGrid(site, 100.0);
  ft.unit = "ft";
  dem = ReadDemFromBuffer(TiffBytes(ft), site);
  ASSERT_TRUE(dem.ok()) << dem.status();
  EXPECT_NEAR(dem->at(layers::kElevation).at(3, 3), 30.48f, 1e-4);
}

TEST(DemInputsTest, ImplausibleFloatHeightsAreRefused) {
  const SiteGrid site = TestSite(20, 20);
  auto st = ReadDemFromBuffer(TiffBytes(OnGrid(site, 54300.0)), site);  // mm read as m
  ASSERT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(Message(st.status()).find("outside [-1000, 9000] m"), std::string::npos) << st.status();
}

TEST(DemInputsTest, RgbaOrthophotoAlphaZeroIsNoData) {
  const SiteGrid site = TestSite(6, 8);
  TiffSpec spec = OnGrid(site);
  spec.type = GDT_Byte;
  spec.bands.assign(4, std::vector<double>(48));
  for (int i = 0; i < 48; ++i) {
    spec.bands[0][i] = i;
    spec.bands[1][i] = 100 + i;
    spec.bands[2][i] = 200;
    spec.bands[3][i] = (i % 8) < 2 ? 0 : 255;  // the two western columns transparent
  }
  spec.interp = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand, GCI_AlphaBand};
  for (bool warp : {false, true}) {
    SCOPED_TRACE(warp ? "warped" : "aligned");
    TiffSpec s = spec;
    if (warp) (*s.geotransform)[3] += 0.01;  // 1 cm north: warped, same cells (nearest)
    auto o = ReadOrthophotoFromBuffer(TiffBytes(s), site);
    ASSERT_TRUE(o.ok()) << o.status();
    EXPECT_EQ(o->covered[0], 0);
    EXPECT_EQ(o->covered[1], 0);
    EXPECT_EQ(o->covered[2], 1);
    EXPECT_EQ(o->rgb[3 * 10 + 0], 10);
    EXPECT_EQ(o->rgb[3 * 10 + 1], 110);
    EXPECT_EQ(o->rgb[3 * 10 + 2], 200);
    EXPECT_EQ(o->rgb[3 * 8], 0);  // transparent: black
  }
  // Four bands without alpha are not guessed at.
  spec.interp = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand, GCI_Undefined};
  auto st = ReadOrthophotoFromBuffer(TiffBytes(spec), site);
  EXPECT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(Message(st.status()).find("4 (r, g, b, alpha)"), std::string::npos) << st.status();
}

TEST(DemInputsTest, PaletteOrthophotoIsExpanded) {
  const SiteGrid site = TestSite(4, 4);
  TiffSpec spec = OnGrid(site);
  spec.type = GDT_Byte;
  spec.bands = {{0, 1, 2, 1, 1, 1, 2, 2, 0, 0, 1, 1, 2, 2, 2, 1}};
  spec.palette = {{0, 0, 0, 255}, {10, 20, 30, 255}, {200, 100, 50, 255}};
  spec.nodata = 0;  // index 0 = no data
  auto o = ReadOrthophotoFromBuffer(TiffBytes(spec), site);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->covered[0], 0);  // index 0 is nodata
  EXPECT_EQ(o->covered[1], 1);
  EXPECT_EQ(o->rgb[3], 10);
  EXPECT_EQ(o->rgb[4], 20);
  EXPECT_EQ(o->rgb[5], 30);
  EXPECT_EQ(o->rgb[6], 200);
  EXPECT_EQ(o->rgb[8], 50);
}

}  // namespace
}  // namespace digmap::io
