// GeoTIFF writers, checked by re-opening the files with GDAL.
#include "core/export/geotiff_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "core/sim/site_simulator.h"
#include "gdal_priv.h"
#include "ogr_spatialref.h"

namespace digmap::exporting {
namespace {

struct Closer {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using Dataset = std::unique_ptr<GDALDataset, Closer>;

Dataset Open(const std::string& path) {
  GDALAllRegister();
  return Dataset(static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly)));
}

std::vector<float> ReadBand(GDALDataset* ds, int band) {
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  std::vector<float> v(static_cast<std::size_t>(w) * h);
  EXPECT_EQ(
      ds->GetRasterBand(band)->RasterIO(GF_Read, 0, 0, w, h, v.data(), w, h, GDT_Float32, 0, 0),
      CE_None);
  return v;
}

bool SameBits(const std::vector<float>& a, const Layer& b) {
  return a.size() == static_cast<std::size_t>(b.size()) &&
         std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

const sim::DayFlight& TinyDay() {
  static const sim::DayFlight* f = [] {
    sim::SimConfig c = sim::SimConfig::Tiny();
    c.with_ortho = true;
    auto s = sim::SiteSimulator::Create(c);
    return new sim::DayFlight(*s->Day(0));
  }();
  return *f;
}

void CheckGeoreference(GDALDataset* ds, const SiteGrid& grid) {
  ASSERT_NE(ds, nullptr);
  EXPECT_EQ(ds->GetRasterXSize(), grid.cols);
  EXPECT_EQ(ds->GetRasterYSize(), grid.rows);
  double gt[6];
  ASSERT_EQ(ds->GetGeoTransform(gt), CE_None);
  const auto want = grid.GeoTransform();
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(gt[i], want[i]) << i;
  EXPECT_DOUBLE_EQ(gt[0], 381000.0);
  EXPECT_DOUBLE_EQ(gt[3], 3951000.0 + 40.0);
  const OGRSpatialReference* srs = ds->GetSpatialRef();
  ASSERT_NE(srs, nullptr);
  EXPECT_TRUE(srs->IsProjected());
  ASSERT_NE(srs->GetAuthorityCode(nullptr), nullptr);
  EXPECT_STREQ(srs->GetAuthorityCode(nullptr), "6691");
}

TEST(GeoTiffWriterTest, ThreeBandDemRoundTrips) {
  const sim::DayFlight& f = TinyDay();
  const std::string path = testing::TempDir() + "/dem3.tif";
  ASSERT_TRUE(WriteDemGeoTiff(f.dem, path).ok());
  Dataset ds = Open(path);
  CheckGeoreference(ds.get(), f.dem.grid());
  ASSERT_EQ(ds->GetRasterCount(), 3);
  const char* names[3] = {"max", "min", "mean"};
  for (int b = 1; b <= 3; ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b);
    EXPECT_EQ(band->GetRasterDataType(), GDT_Float32);
    int has = 0;
    const double nodata = band->GetNoDataValue(&has);
    EXPECT_TRUE(has);
    EXPECT_TRUE(std::isnan(nodata));
    EXPECT_STREQ(band->GetDescription(), names[b - 1]);
    EXPECT_TRUE(SameBits(ReadBand(ds.get(), b), f.dem.at(names[b - 1]))) << names[b - 1];
  }
  // Missing cells are NaN in the file.
  const auto v = ReadBand(ds.get(), 1);
  int nan = 0;
  for (float x : v) nan += std::isnan(x) ? 1 : 0;
  EXPECT_EQ(nan, f.dem.at("max").size() - f.dem.at("max").CountValid());
  EXPECT_GT(nan, 0);
}

TEST(GeoTiffWriterTest, OneBandDem) {
  const sim::DayFlight& f = TinyDay();
  LayeredRaster one(f.dem.grid());
  ASSERT_TRUE(one.Add("elevation", f.dem.at("mean")).ok());
  const std::string path = testing::TempDir() + "/dem1.tif";
  GeoTiffOptions opt;
  opt.compress = "NONE";
  ASSERT_TRUE(WriteDemGeoTiff(one, path, opt).ok());
  Dataset ds = Open(path);
  CheckGeoreference(ds.get(), f.dem.grid());
  ASSERT_EQ(ds->GetRasterCount(), 1);
  EXPECT_TRUE(SameBits(ReadBand(ds.get(), 1), f.dem.at("mean")));
}

TEST(GeoTiffWriterTest, LabelRaster) {
  const sim::DayFlight& f = TinyDay();
  const std::string path = testing::TempDir() + "/labels.tif";
  ASSERT_TRUE(WriteLayerGeoTiff(f.truth.labels, f.dem.grid(), path, "label").ok());
  Dataset ds = Open(path);
  CheckGeoreference(ds.get(), f.dem.grid());
  EXPECT_TRUE(SameBits(ReadBand(ds.get(), 1), f.truth.labels));
}

TEST(GeoTiffWriterTest, RgbOrthophoto) {
  const sim::DayFlight& f = TinyDay();
  ASSERT_TRUE(f.ortho.has_value());
  const std::string path = testing::TempDir() + "/ortho.tif";
  ASSERT_TRUE(WriteRgbGeoTiff(f.dem.grid(), f.ortho->rgb, path).ok());
  Dataset ds = Open(path);
  CheckGeoreference(ds.get(), f.dem.grid());
  ASSERT_EQ(ds->GetRasterCount(), 3);
  EXPECT_EQ(ds->GetRasterBand(1)->GetRasterDataType(), GDT_Byte);
  EXPECT_EQ(ds->GetRasterBand(1)->GetColorInterpretation(), GCI_RedBand);
  EXPECT_EQ(ds->GetRasterBand(3)->GetColorInterpretation(), GCI_BlueBand);
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  int bands[3] = {1, 2, 3};
  ASSERT_EQ(ds->RasterIO(GF_Read, 0, 0, w, h, rgb.data(), w, h, GDT_Byte, 3, bands, 3,
                         static_cast<GSpacing>(w) * 3, 1, nullptr),
            CE_None);
  EXPECT_EQ(rgb, f.ortho->rgb);
}

TEST(GeoTiffWriterTest, RejectsBadInput) {
  const sim::DayFlight& f = TinyDay();
  SiteGrid bad = f.dem.grid();
  bad.crs = "EPSG:not-a-code";
  EXPECT_EQ(WriteLayerGeoTiff(f.truth.labels, bad, testing::TempDir() + "/bad.tif").code(),
            absl::StatusCode::kInvalidArgument);
  Layer small(3, 3, 0.0f);
  EXPECT_EQ(WriteLayerGeoTiff(small, f.dem.grid(), testing::TempDir() + "/bad.tif").code(),
            absl::StatusCode::kInvalidArgument);
  GeoTiffOptions opt;
  opt.compress = "JPEG2000";
  EXPECT_EQ(WriteDemGeoTiff(f.dem, testing::TempDir() + "/bad.tif", opt).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(WriteDemGeoTiff(f.dem, "/nonexistent-dir/x.tif").code(), absl::StatusCode::kInternal);
  EXPECT_EQ(WriteRgbGeoTiff(f.dem.grid(), {1, 2, 3}, testing::TempDir() + "/bad.tif").code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(GeoTiffWriterTest, EpsgCodeOf) {
  EXPECT_EQ(EpsgCodeOf("EPSG:6691"), 6691);
  EXPECT_EQ(EpsgCodeOf("EPSG:32654"), 32654);
  EXPECT_EQ(EpsgCodeOf("nonsense"), 0);
}

}  // namespace
}  // namespace digmap::exporting
