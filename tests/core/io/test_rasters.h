// GeoTIFFs for the io tests, written with GDAL in memory or to a path.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/grid/site_grid.h"
#include "gdal.h"

namespace digmap::io::testing {

struct TiffSpec {
  int rows = 0;
  int cols = 0;
  GDALDataType type = GDT_Float32;
  std::vector<std::vector<double>> bands;  // rows * cols each, row-major
  std::optional<std::array<double, 6>> geotransform;
  std::string srs;  // anything OSRSetFromUserInput takes; "" = none
  std::optional<double> nodata;
  std::string unit;  // band unit type ("" = none)
  std::optional<std::pair<double, double>> scale_offset;
  std::vector<GDALColorInterp> interp;        // per band, optional
  std::vector<std::array<short, 4>> palette;  // colour table of band 1, optional
  std::vector<std::string> creation_options;  // e.g. "COMPRESS=DEFLATE"
};

// The site the tests use: EPSG:6677 at (381000, 3951000), 0.25 m cells.
[[nodiscard]] SiteGrid TestSite(int rows, int cols, double cell = 0.25);

// A spec on `site`'s own grid, one band of `fill`.
[[nodiscard]] TiffSpec OnGrid(const SiteGrid& site, double fill = 10.0);

void WriteTiff(const std::string& path, const TiffSpec& spec);
[[nodiscard]] std::vector<std::uint8_t> TiffBytes(const TiffSpec& spec);
[[nodiscard]] std::vector<std::uint8_t> FileBytes(const std::string& path);

}  // namespace digmap::io::testing
