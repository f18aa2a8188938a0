// Round trips through the ingest module: exported DEMs and point clouds read back by io.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/export/geotiff_writer.h"
#include "core/export/point_cloud_writer.h"
#include "core/io/dem_reader.h"
#include "core/io/point_cloud.h"
#include "core/sim/site_simulator.h"

namespace digmap::exporting {
namespace {

const sim::DayFlight& TinyDay() {
  static const sim::DayFlight* f =
      new sim::DayFlight(*sim::SiteSimulator::Create(sim::SimConfig::Tiny())->Day(1));
  return *f;
}

TEST(ExportIoTest, DemGeoTiffReadsBackBitExact) {
  const sim::DayFlight& f = TinyDay();
  const std::string path = testing::TempDir() + "/io_dem.tif";
  ASSERT_TRUE(WriteDemGeoTiff(f.dem, path).ok());
  auto back = io::ReadDem(path, f.dem.grid());
  ASSERT_TRUE(back.ok()) << back.status();
  for (const char* name : {"max", "min", "mean"}) {
    ASSERT_TRUE(back->Has(name)) << name;
    EXPECT_TRUE(back->at(name) == f.dem.at(name)) << name;
  }
}

void CheckCloud(const std::string& path, const sim::DayFlight& f) {
  auto r = io::ReadPointCloud(path, f.dem.grid());
  ASSERT_TRUE(r.ok()) << r.status();
  const Layer& mx = f.dem.at("max");
  const Layer& rmax = r->raster.at("max");
  const Layer& rmin = r->raster.at("min");
  const Layer& count = r->raster.at("count");
  int mismatches = 0;
  for (int row = 0; row < mx.rows(); ++row) {
    for (int c = 0; c < mx.cols(); ++c) {
      const float want = mx.at(row, c);
      if (std::isnan(want)) {
        EXPECT_EQ(count.at(row, c), 0.0f);
        continue;
      }
      EXPECT_EQ(count.at(row, c), row % 2 == 0 ? 3.0f : 1.0f);
      // LAS stores millimetres; PLY float z is exact.
      if (std::abs(rmax.at(row, c) - want) > 6e-4f ||
          std::abs(rmin.at(row, c) - f.dem.at("min").at(row, c)) > 6e-4f)
        ++mismatches;
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(ExportIoTest, PlyAndLasReadBackOntoTheGrid) {
  const sim::DayFlight& f = TinyDay();
  const PointCloud cloud = PointCloudFromDem(f.dem, &f.truth.labels, {}, 3);
  const std::string ply = testing::TempDir() + "/io_cloud.ply";
  const std::string las = testing::TempDir() + "/io_cloud.las";
  ASSERT_TRUE(WritePly(cloud, ply).ok());
  ASSERT_TRUE(WriteLas(cloud, las).ok());
  CheckCloud(ply, f);
  CheckCloud(las, f);
  LasOptions zero;
  zero.point_format = 0;
  ASSERT_TRUE(WriteLas(cloud, las, zero).ok());
  CheckCloud(las, f);
}

}  // namespace
}  // namespace digmap::exporting
