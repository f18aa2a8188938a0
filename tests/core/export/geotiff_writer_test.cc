// GeoTIFF writers, checked by re-opening the files with GDAL.
#include "core/export/geotiff_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "core/sim/site_simulator.h"
#include "cpl_vsi.h"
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

// A 1100 x 900 layer with a smooth surface and NaN holes, on the TinyDay grid's CRS.
struct BigLayer {
  SiteGrid grid;
  Layer layer;
};
const BigLayer& Big() {
  static const BigLayer* b = [] {
    auto* out = new BigLayer;
    out->grid.origin_x = 381000.0;
    out->grid.origin_y = 3951000.0;
    out->grid.rows = 900;
    out->grid.cols = 1100;
    out->layer = Layer(900, 1100);
    for (int r = 0; r < 900; ++r)
      for (int c = 0; c < 1100; ++c)
        out->layer.at(r, c) = (r * 7 + c * 3) % 97 == 0 ? kMissing : 10.0f + 0.01f * r + 0.002f * c;
    return out;
  }();
  return *b;
}

std::vector<float> ReadWindow(GDALDataset* ds, int band, int x, int y, int w, int h) {
  std::vector<float> v(static_cast<std::size_t>(w) * h);
  EXPECT_EQ(
      ds->GetRasterBand(band)->RasterIO(GF_Read, x, y, w, h, v.data(), w, h, GDT_Float32, 0, 0),
      CE_None);
  return v;
}

bool SameBitsAsWindow(const std::vector<float>& got, const Layer& l, const CellWindow& w) {
  if (got.size() != static_cast<std::size_t>(w.rows) * w.cols) return false;
  for (int r = 0; r < w.rows; ++r)
    if (std::memcmp(got.data() + static_cast<std::size_t>(r) * w.cols, l.row_ptr(w.row + r) + w.col,
                    sizeof(float) * w.cols) != 0)
      return false;
  return true;
}

TEST(GeoTiffWriterTest, CogHasTilesOverviewsAndTheSameValues) {
  const BigLayer& b = Big();
  const std::string path = testing::TempDir() + "/big_cog.tif";
  GeoTiffOptions opt;
  opt.cog = true;
  opt.overview_resampling = "AVERAGE";
  ASSERT_TRUE(WriteLayerGeoTiff(b.layer, b.grid, path, "height", opt).ok());
  Dataset ds = Open(path);
  ASSERT_NE(ds, nullptr);
  EXPECT_STREQ(ds->GetDriver()->GetDescription(), "GTiff");
  const char* layout = ds->GetMetadataItem("LAYOUT", "IMAGE_STRUCTURE");
  ASSERT_NE(layout, nullptr);
  EXPECT_STREQ(layout, "COG");
  EXPECT_STREQ(ds->GetMetadataItem("COMPRESSION", "IMAGE_STRUCTURE"), "DEFLATE");
  GDALRasterBand* band = ds->GetRasterBand(1);
  int bx = 0, by = 0;
  band->GetBlockSize(&bx, &by);
  EXPECT_EQ(bx, 256);
  EXPECT_EQ(by, 256);
  EXPECT_GE(band->GetOverviewCount(), 2);  // 550 x 450, 275 x 225
  int has = 0;
  EXPECT_TRUE(std::isnan(band->GetNoDataValue(&has)));
  EXPECT_TRUE(has);
  EXPECT_STREQ(band->GetDescription(), "height");
  double gt[6];
  ASSERT_EQ(ds->GetGeoTransform(gt), CE_None);
  const auto want = b.grid.GeoTransform();
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(gt[i], want[i]) << i;
  EXPECT_STREQ(ds->GetSpatialRef()->GetAuthorityCode(nullptr), "6691");
  EXPECT_TRUE(SameBits(ReadBand(ds.get(), 1), b.layer));
}

TEST(GeoTiffWriterTest, WindowShiftsTheGeotransform) {
  const BigLayer& b = Big();
  const CellWindow w{100, 200, 300, 400};
  for (bool cog : {false, true}) {
    const std::string path = testing::TempDir() + (cog ? "/window_cog.tif" : "/window.tif");
    GeoTiffOptions opt;
    opt.cog = cog;
    opt.window = w;
    ASSERT_TRUE(WriteLayerGeoTiff(b.layer, b.grid, path, "height", opt).ok());
    Dataset ds = Open(path);
    ASSERT_NE(ds, nullptr);
    EXPECT_EQ(ds->GetRasterXSize(), 400);
    EXPECT_EQ(ds->GetRasterYSize(), 300);
    double gt[6];
    ASSERT_EQ(ds->GetGeoTransform(gt), CE_None);
    EXPECT_DOUBLE_EQ(gt[0], 381000.0 + 200 * 0.25);
    EXPECT_DOUBLE_EQ(gt[3], 3951000.0 + 900 * 0.25 - 100 * 0.25);
    EXPECT_DOUBLE_EQ(gt[1], 0.25);
    EXPECT_DOUBLE_EQ(gt[5], -0.25);
    EXPECT_TRUE(SameBitsAsWindow(ReadWindow(ds.get(), 1, 0, 0, 400, 300), b.layer, w)) << cog;
    // A cell's world centre reads the same value from the window as from the site.
    const CellIndex cell{250, 333};
    const WorldPoint p = b.grid.CellCenter(cell);
    const int px = static_cast<int>(std::floor((p.x - gt[0]) / gt[1]));
    const int py = static_cast<int>(std::floor((p.y - gt[3]) / gt[5]));
    EXPECT_EQ(ReadWindow(ds.get(), 1, px, py, 1, 1)[0], b.layer.at(cell));
  }
  // RGB windows too.
  const sim::DayFlight& f = TinyDay();
  GeoTiffOptions opt;
  opt.window = CellWindow{10, 20, 30, 40};
  const std::string path = testing::TempDir() + "/ortho_window.tif";
  ASSERT_TRUE(WriteRgbGeoTiff(f.dem.grid(), f.ortho->rgb, path, opt).ok());
  Dataset ds = Open(path);
  ASSERT_NE(ds, nullptr);
  std::vector<std::uint8_t> rgb(40 * 30 * 3);
  int bands[3] = {1, 2, 3};
  ASSERT_EQ(ds->RasterIO(GF_Read, 0, 0, 40, 30, rgb.data(), 40, 30, GDT_Byte, 3, bands, 3, 40 * 3,
                         1, nullptr),
            CE_None);
  const int cols = f.dem.grid().cols;
  for (int r = 0; r < 30; ++r)
    for (int c = 0; c < 40 * 3; ++c)
      ASSERT_EQ(rgb[static_cast<std::size_t>(r) * 120 + c],
                f.ortho->rgb[(static_cast<std::size_t>(r + 10) * cols + 20) * 3 + c]);
}

TEST(GeoTiffWriterTest, WindowsAreChecked) {
  const BigLayer& b = Big();
  GeoTiffOptions opt;
  opt.window = CellWindow{800, 0, 200, 10};  // leaves the grid to the south
  EXPECT_EQ(WriteLayerGeoTiff(b.layer, b.grid, testing::TempDir() + "/bad.tif", "v", opt).code(),
            absl::StatusCode::kInvalidArgument);
  opt.window = CellWindow{0, 0, 0, 10};
  EXPECT_EQ(WriteLayerGeoTiff(b.layer, b.grid, testing::TempDir() + "/bad.tif", "v", opt).code(),
            absl::StatusCode::kInvalidArgument);
  GeoTiffOptions resampling;
  resampling.overview_resampling = "LANCZOS9";
  EXPECT_EQ(resampling.Validate().code(), absl::StatusCode::kInvalidArgument);
  // World bounds -> window: the cells the rectangle meets, clipped to the site.
  auto w = WindowFromBounds(b.grid, 381010.1, 3951100.0, 381020.0, 3951110.3);
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_EQ(w->col, 40);                 // floor(10.1 / 0.25)
  EXPECT_EQ(w->col + w->cols - 1, 80);   // 20.0 m is on an edge: the cell east of it
  EXPECT_EQ(w->row, 458);                // floor((225 - 110.3) / 0.25)
  EXPECT_EQ(w->row + w->rows - 1, 500);  // floor((225 - 100) / 0.25)
  auto clipped = WindowFromBounds(b.grid, 380000.0, 3950000.0, 381001.0, 3951001.0);
  ASSERT_TRUE(clipped.ok());
  EXPECT_EQ(*clipped, (CellWindow{896, 0, 4, 5}));
  EXPECT_EQ(WindowFromBounds(b.grid, 0, 0, 1, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(WindowFromBounds(b.grid, 381020.0, 3951000.0, 381010.0, 3951010.0).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(GeoTiffWriterTest, EncodesAnyLayerInMemory) {
  const BigLayer& b = Big();
  GeoTiffOptions opt;
  opt.cog = true;
  auto bytes = EncodeFloatGeoTiff(b.grid, {&b.layer}, {"height"}, opt);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  const std::string name = "/vsimem/export_test_cog.tif";
  VSILFILE* fp = VSIFileFromMemBuffer(name.c_str(), bytes->data(), bytes->size(), FALSE);
  ASSERT_NE(fp, nullptr);
  VSIFCloseL(fp);
  {
    Dataset ds = Open(name);
    ASSERT_NE(ds, nullptr);
    EXPECT_STREQ(ds->GetMetadataItem("LAYOUT", "IMAGE_STRUCTURE"), "COG");
    EXPECT_TRUE(SameBits(ReadBand(ds.get(), 1), b.layer));
  }
  VSIUnlink(name.c_str());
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
