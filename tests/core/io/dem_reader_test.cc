// DEM ingest: GeoTIFFs written here with GDAL, read back, warped, and rejected clearly.
#include "core/io/dem_reader.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "core/export/geotiff_writer.h"
#include "cpl_conv.h"
#include "gdal.h"
#include "gtest/gtest.h"
#include "ogr_srs_api.h"
#include "tests/core/io/test_rasters.h"

namespace digmap::io {
namespace {

namespace fs = std::filesystem;

class DemReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    GDALAllRegister();
    dir_ = fs::temp_directory_path() /
           ("digmap_dem_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // Writes a float32 GeoTIFF. `bands[b]` is rows*cols row-major. `srs` is anything
  // OSRSetFromUserInput takes, "" for none; `gt` null for no geotransform.
  std::string WriteTiff(const std::string& name, int rows, int cols,
                        const std::vector<std::vector<float>>& bands, const double* gt,
                        const std::string& srs, const double* nodata = nullptr,
                        const std::vector<std::string>& descriptions = {}) {
    const std::string path = Path(name);
    GDALDatasetH ds = GDALCreate(GDALGetDriverByName("GTiff"), path.c_str(), cols, rows,
                                 static_cast<int>(bands.size()), GDT_Float32, nullptr);
    EXPECT_NE(ds, nullptr);
    if (gt != nullptr) GDALSetGeoTransform(ds, const_cast<double*>(gt));
    if (!srs.empty()) {
      OGRSpatialReferenceH s = OSRNewSpatialReference(nullptr);
      EXPECT_EQ(OSRSetFromUserInput(s, srs.c_str()), OGRERR_NONE) << srs;
      char* wkt = nullptr;
      OSRExportToWkt(s, &wkt);
      GDALSetProjection(ds, wkt);
      CPLFree(wkt);
      OSRDestroySpatialReference(s);
    }
    for (std::size_t b = 0; b < bands.size(); ++b) {
      GDALRasterBandH band = GDALGetRasterBand(ds, static_cast<int>(b) + 1);
      if (nodata != nullptr) GDALSetRasterNoDataValue(band, *nodata);
      if (b < descriptions.size()) GDALSetDescription(band, descriptions[b].c_str());
      EXPECT_EQ(GDALRasterIO(band, GF_Write, 0, 0, cols, rows, const_cast<float*>(bands[b].data()),
                             cols, rows, GDT_Float32, 0, 0),
                CE_None);
    }
    GDALClose(ds);
    return path;
  }

  fs::path dir_;
};

SiteGrid Site(int rows, int cols, double cell = 0.25) {
  return testing::TestSite(rows, cols, cell);
}

std::vector<float> Ramp(int rows, int cols, float scale = 0.01f) {
  std::vector<float> v(static_cast<std::size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) v[r * cols + c] = 10.0f + scale * (r * cols + c);
  return v;
}

TEST_F(DemReaderTest, ReadsOneBandOnSameGridWithNodata) {
  const SiteGrid site = Site(20, 30);
  const auto gt = site.GeoTransform();
  std::vector<float> v = Ramp(20, 30);
  v[5] = -9999.0f;
  v[40] = std::numeric_limits<float>::quiet_NaN();
  const double nodata = -9999.0;
  const std::string path = WriteTiff("one.tif", 20, 30, {v}, gt.data(), "EPSG:6677", &nodata);
  auto dem = ReadDem(path, site);
  ASSERT_TRUE(dem.ok()) << dem.status();
  ASSERT_TRUE(dem->Has(layers::kElevation));
  const Layer& e = dem->at(layers::kElevation);
  EXPECT_TRUE(std::isnan(e.at(0, 5)));
  EXPECT_TRUE(std::isnan(e.at(1, 10)));
  EXPECT_FLOAT_EQ(e.at(3, 7), v[3 * 30 + 7]);
  EXPECT_EQ(e.CountValid(), 20 * 30 - 2);
  EXPECT_EQ(dem->grid(), site);
}

TEST_F(DemReaderTest, ReadsThreeBandAlternateRowFormat) {
  const SiteGrid site = Site(6, 8);
  const auto gt = site.GeoTransform();
  std::vector<float> mx = Ramp(6, 8), mn = mx, me = mx;
  for (int r = 0; r < 6; r += 2) {
    for (int c = 0; c < 8; ++c) {
      mx[r * 8 + c] += 1.0f;
      mn[r * 8 + c] -= 1.0f;
    }
  }
  const std::string path = WriteTiff("three.tif", 6, 8, {mx, mn, me}, gt.data(), "EPSG:6677");
  auto dem = ReadDem(path, site);
  ASSERT_TRUE(dem.ok()) << dem.status();
  EXPECT_FLOAT_EQ(dem->at(layers::kMax).at(0, 3), mx[3]);
  EXPECT_FLOAT_EQ(dem->at(layers::kMin).at(0, 3), mn[3]);
  EXPECT_FLOAT_EQ(dem->at(layers::kMean).at(0, 3), me[3]);
  // Odd rows: one value in all three.
  EXPECT_FLOAT_EQ(dem->at(layers::kMax).at(1, 3), dem->at(layers::kMin).at(1, 3));
  // Band descriptions decide the layer when all three are named.
  const std::string named = WriteTiff("named.tif", 6, 8, {mn, mx, me}, gt.data(), "EPSG:6677",
                                      nullptr, {"min", "max", "mean"});
  auto dem2 = ReadDem(named, site);
  ASSERT_TRUE(dem2.ok()) << dem2.status();
  EXPECT_FLOAT_EQ(dem2->at(layers::kMax).at(0, 3), mx[3]);
  EXPECT_FLOAT_EQ(dem2->at(layers::kMin).at(0, 3), mn[3]);
}

TEST_F(DemReaderTest, AlignedSubAreaLandsInItsWindow) {
  const SiteGrid site = Site(40, 40);
  // A 10 x 10 tile whose north-west corner is site cell (5, 12).
  const double gt[6] = {site.origin_x + 12 * 0.25,       0.25, 0,
                        site.origin_y + (40 - 5) * 0.25, 0,    -0.25};
  const std::string path = WriteTiff("tile.tif", 10, 10, {Ramp(10, 10)}, gt, "EPSG:6677");
  DemReadOptions small_tile;  // 6.25% of the site: below the default minimum coverage
  small_tile.min_site_coverage = 0.05;
  auto dem = ReadDem(path, site, small_tile);
  ASSERT_TRUE(dem.ok()) << dem.status();
  const Layer& e = dem->at(layers::kElevation);
  EXPECT_EQ(e.CountValid(), 100);
  EXPECT_FLOAT_EQ(e.at(5, 12), 10.0f);
  EXPECT_FLOAT_EQ(e.at(14, 21), 10.0f + 0.01f * 99);
  EXPECT_TRUE(std::isnan(e.at(4, 12)));
}

TEST_F(DemReaderTest, ResamplesCoarserCellsOntoSiteGrid) {
  const SiteGrid site = Site(20, 20, 0.25);
  const double gt[6] = {site.origin_x, 0.5, 0, site.origin_y + 5.0, 0, -0.5};
  const std::string path = WriteTiff("coarse.tif", 10, 10, {Ramp(10, 10, 1.0f)}, gt, "EPSG:6677");
  auto dem = ReadDem(path, site);
  ASSERT_TRUE(dem.ok()) << dem.status();
  const Layer& e = dem->at(layers::kElevation);
  EXPECT_EQ(e.CountValid(), 400);
  // Nearest: site cell (2r..2r+1, 2c..2c+1) takes file cell (r, c).
  EXPECT_FLOAT_EQ(e.at(0, 0), 10.0f);
  EXPECT_FLOAT_EQ(e.at(1, 1), 10.0f);
  EXPECT_FLOAT_EQ(e.at(5, 7), 10.0f + 2 * 10 + 3);
}

TEST_F(DemReaderTest, WarpsFromAnotherCrs) {
  // File in WGS84 lon/lat; site in UTM 33N. z = 1e4 * (lon - 15) is linear in lon.
  const int n = 200;
  const double lon0 = 15.0, lat1 = 45.001, step = 0.001 / n;
  const double gt[6] = {lon0, step, 0, lat1, 0, -step};
  std::vector<float> v(n * n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) v[r * n + c] = static_cast<float>(1e4 * (c + 0.5) * step);
  const std::string path = WriteTiff("wgs84.tif", n, n, {v}, gt, "EPSG:4326");
  // Site grid around the tile centre in UTM 33N.
  OGRSpatialReferenceH wgs = OSRNewSpatialReference(nullptr);
  OGRSpatialReferenceH utm = OSRNewSpatialReference(nullptr);
  OSRSetFromUserInput(wgs, "EPSG:4326");
  OSRSetFromUserInput(utm, "EPSG:32633");
  OSRSetAxisMappingStrategy(wgs, OAMS_TRADITIONAL_GIS_ORDER);
  OSRSetAxisMappingStrategy(utm, OAMS_TRADITIONAL_GIS_ORDER);
  OGRCoordinateTransformationH to_utm = OCTNewCoordinateTransformation(wgs, utm);
  OGRCoordinateTransformationH to_wgs = OCTNewCoordinateTransformation(utm, wgs);
  double x = lon0 + 0.0005, y = 45.0005;
  ASSERT_TRUE(OCTTransform(to_utm, 1, &x, &y, nullptr));
  SiteGrid site;
  site.crs = "EPSG:32633";
  site.cell_size = 0.25;
  site.rows = site.cols = 160;  // 40 m, inside the ~78 x 111 m tile
  site.origin_x = std::floor(x) - 20.0;
  site.origin_y = std::floor(y) - 20.0;
  DemReadOptions opt;
  opt.resampling = Resampling::kBilinear;
  auto dem = ReadDem(path, site, opt);
  ASSERT_TRUE(dem.ok()) << dem.status();
  const Layer& e = dem->at(layers::kElevation);
  EXPECT_EQ(e.CountValid(), site.num_cells());
  for (CellIndex cell : {CellIndex{0, 0}, CellIndex{80, 80}, CellIndex{159, 13}}) {
    const WorldPoint p = site.CellCenter(cell);
    double lon = p.x, lat = p.y;
    ASSERT_TRUE(OCTTransform(to_wgs, 1, &lon, &lat, nullptr));
    EXPECT_NEAR(e.at(cell), 1e4 * (lon - lon0), 0.02) << cell.row << "," << cell.col;
  }
  OCTDestroyCoordinateTransformation(to_utm);
  OCTDestroyCoordinateTransformation(to_wgs);
  OSRDestroySpatialReference(wgs);
  OSRDestroySpatialReference(utm);
}

TEST_F(DemReaderTest, ClearErrors) {
  const SiteGrid site = Site(10, 10);
  const auto gt = site.GeoTransform();
  EXPECT_EQ(ReadDem(Path("missing.tif"), site).status().code(), absl::StatusCode::kNotFound);
  { std::ofstream(Path("empty.tif")); }
  EXPECT_EQ(ReadDem(Path("empty.tif"), site).status().code(), absl::StatusCode::kInvalidArgument);
  { std::ofstream(Path("junk.tif")) << "this is not a tiff at all"; }
  auto junk = ReadDem(Path("junk.tif"), site);
  EXPECT_EQ(junk.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(junk.status().message()).find("not a raster"), std::string::npos);
  // Not georeferenced.
  const std::string nogt = WriteTiff("nogt.tif", 10, 10, {Ramp(10, 10)}, nullptr, "");
  auto st = ReadDem(nogt, site);
  EXPECT_EQ(st.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(st.status().message()).find("not georeferenced"), std::string::npos);
  // No CRS: rejected unless assumed.
  const std::string nocrs = WriteTiff("nocrs.tif", 10, 10, {Ramp(10, 10)}, gt.data(), "");
  EXPECT_EQ(ReadDem(nocrs, site).status().code(), absl::StatusCode::kFailedPrecondition);
  DemReadOptions assume;
  assume.assume_site_crs = true;
  EXPECT_TRUE(ReadDem(nocrs, site, assume).ok());
  // A CRS with no transformation to the site's (a local engineering CRS).
  const std::string local = WriteTiff("local.tif", 10, 10, {Ramp(10, 10)}, gt.data(),
                                      "LOCAL_CS[\"site local\",UNIT[\"metre\",1]]");
  auto lc = ReadDem(local, site);
  EXPECT_EQ(lc.status().code(), absl::StatusCode::kFailedPrecondition) << lc.status();
  // All nodata.
  const std::vector<float> nan(100, std::numeric_limits<float>::quiet_NaN());
  const std::string allnan = WriteTiff("nan.tif", 10, 10, {nan}, gt.data(), "EPSG:6677");
  EXPECT_EQ(ReadDem(allnan, site).status().code(), absl::StatusCode::kInvalidArgument);
  // No overlap with the site.
  const double far[6] = {site.origin_x + 1000, 0.25, 0, site.origin_y + 1000, 0, -0.25};
  const std::string away = WriteTiff("away.tif", 10, 10, {Ramp(10, 10)}, far, "EPSG:6677");
  EXPECT_EQ(ReadDem(away, site).status().code(), absl::StatusCode::kInvalidArgument);
  // Two bands.
  const std::string two =
      WriteTiff("two.tif", 10, 10, {Ramp(10, 10), Ramp(10, 10)}, gt.data(), "EPSG:6677");
  EXPECT_EQ(ReadDem(two, site).status().code(), absl::StatusCode::kInvalidArgument);
  // Size limits.
  const std::string ok = WriteTiff("ok.tif", 10, 10, {Ramp(10, 10)}, gt.data(), "EPSG:6677");
  DemReadOptions small;
  small.max_source_cells = 99;
  EXPECT_EQ(ReadDem(ok, site, small).status().code(), absl::StatusCode::kResourceExhausted);
  small = DemReadOptions();
  small.max_site_cells = 50;
  EXPECT_EQ(ReadDem(ok, site, small).status().code(), absl::StatusCode::kResourceExhausted);
  small.max_site_cells = 0;
  EXPECT_EQ(ReadDem(ok, site, small).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(DemReaderTest, ReadsFromMemoryBuffer) {
  const SiteGrid site = Site(12, 9);
  LayeredRaster dem(site);
  Layer& mx = dem.Add(layers::kMax, 3.0f);
  dem.Add(layers::kMin, 1.0f);
  dem.Add(layers::kMean, 2.0f);
  mx.at(4, 4) = kMissing;
  auto bytes = exporting::EncodeDemGeoTiff(dem);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  ASSERT_GT(bytes->size(), 100u);
  auto back = ReadDemFromBuffer(*bytes, site);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->at(layers::kMax), dem.at(layers::kMax));
  EXPECT_EQ(back->at(layers::kMin), dem.at(layers::kMin));
  EXPECT_EQ(back->at(layers::kMean), dem.at(layers::kMean));
  EXPECT_EQ(ReadDemFromBuffer({}, site).status().code(), absl::StatusCode::kInvalidArgument);
  const std::vector<std::uint8_t> junk = {1, 2, 3, 4, 5};
  EXPECT_EQ(ReadDemFromBuffer(junk, site).status().code(), absl::StatusCode::kInvalidArgument);
  // Written file round trip and header inspection.
  ASSERT_TRUE(exporting::WriteDemGeoTiff(dem, Path("w.tif")).ok());
  auto info = InspectDem(Path("w.tif"));
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->bands, 3);
  EXPECT_EQ(info->rows, 12);
  EXPECT_TRUE(info->has_geotransform);
  EXPECT_FALSE(info->crs_wkt.empty());
}

}  // namespace
// An RGB orthophoto written with core/export comes back byte for byte on its own grid, and
// on a grid reaching beyond it the cells it does not cover are flagged.
TEST_F(DemReaderTest, OrthophotoRoundTripAndCoverage) {
  const SiteGrid site = Site(8, 12);
  std::vector<std::uint8_t> rgb(3 * 8 * 12);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<std::uint8_t>((i * 37) % 256);
  const std::string path = Path("ortho.tif");
  ASSERT_TRUE(exporting::WriteRgbGeoTiff(site, rgb, path).ok());
  std::ifstream in(path, std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
  auto o = ReadOrthophotoFromBuffer(bytes, site);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->rgb, rgb);
  EXPECT_EQ(o->covered, std::vector<std::uint8_t>(8 * 12, 1));
  // Four more columns to the east: not covered, black.
  SiteGrid wider = site;
  wider.cols = 16;
  o = ReadOrthophotoFromBuffer(bytes, wider);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->covered[0], 1);
  EXPECT_EQ(o->covered[13], 0);
  EXPECT_EQ(o->rgb[3 * 13], 0);
  EXPECT_EQ(o->rgb[3 * 17], rgb[3 * 13]);  // row 1, column 1 of both
  // A DEM (one band) is not an orthophoto; garbage is not a raster.
  const double gt[6] = {381000.0, 0.25, 0.0, 3951002.0, 0.0, -0.25};
  const std::string dem = WriteTiff("dem.tif", 8, 12, {Ramp(8, 12)}, gt, "EPSG:6677");
  std::ifstream din(dem, std::ios::binary);
  const std::vector<std::uint8_t> dem_bytes((std::istreambuf_iterator<char>(din)), {});
  EXPECT_EQ(ReadOrthophotoFromBuffer(dem_bytes, site).status().code(),
            absl::StatusCode::kInvalidArgument);
  const std::vector<std::uint8_t> junk = {1, 2, 3, 4};
  auto bad = ReadOrthophotoFromBuffer(junk, site);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("orthophoto"), std::string::npos) << bad.status();
}

}  // namespace digmap::io
