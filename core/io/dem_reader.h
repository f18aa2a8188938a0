// GeoTIFF (any GDAL raster) DEM ingest onto the site grid (writing: core/export).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/grid/raster.h"
#include "core/grid/site_grid.h"

namespace digmap::io {

enum class Resampling {
  kNearest,  // keeps measured values (and the alternate-row format on an aligned grid)
  kBilinear,
  kAverage,
};

struct DemReadOptions {
  // Limits against absurd inputs (RESOURCE_EXHAUSTED above them).
  std::int64_t max_source_cells = 1'000'000'000;  // rows x cols of the file
  std::int64_t max_site_cells = 1'000'000'000;    // rows x cols of the target site grid
  Resampling resampling = Resampling::kNearest;   // used only when warping
  // A file without a CRS is rejected (FAILED_PRECONDITION) unless this is set, in which
  // case its coordinates are taken to be in the site CRS.
  bool assume_site_crs = false;

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;
};

// What a DEM file is, without reading its pixels.
struct DemInfo {
  int rows = 0;
  int cols = 0;
  int bands = 0;
  bool has_geotransform = false;
  std::array<double, 6> geotransform{};
  std::string crs_wkt;  // empty when the file has no CRS
  bool has_nodata = false;
  double nodata = 0.0;
};

// Reads a DEM onto `site`. 1 band -> layer "elevation"; 3 bands -> layers "max", "min",
// "mean" (band order, or band descriptions "max"/"min"/"mean" when all three are set; the
// paper's alternate-row format passes through unchanged). Nodata values and NaN become NaN.
// When CRS, origin or cell size differ from the site's the file is warped with GDAL
// (GDALWarp) onto the site grid; otherwise the overlapping window is copied as is. Cells
// of the site the file does not cover are NaN.
// Errors: NOT_FOUND (no such file); INVALID_ARGUMENT (empty file, not a raster GDAL can
// read, zero size, band count other than 1 or 3, bad site grid, no valid height on the site
// grid); FAILED_PRECONDITION (no geotransform = not georeferenced; no CRS without
// assume_site_crs; no transformation between the file's CRS and the site's);
// RESOURCE_EXHAUSTED (beyond the cell limits).
[[nodiscard]] absl::StatusOr<LayeredRaster> ReadDem(const std::string& path, const SiteGrid& site,
                                                    const DemReadOptions& options = {});

// Same from bytes in memory (an upload), through GDAL's /vsimem/.
[[nodiscard]] absl::StatusOr<LayeredRaster> ReadDemFromBuffer(std::span<const std::uint8_t> bytes,
                                                              const SiteGrid& site,
                                                              const DemReadOptions& options = {});

// An RGB orthophoto on the site grid: rows x cols x 3 bytes (r, g, b), row 0 north, and
// per cell whether the file covers it (uncovered cells are black).
struct OrthophotoRaster {
  int rows = 0;
  int cols = 0;
  std::vector<std::uint8_t> rgb;
  std::vector<std::uint8_t> covered;  // 1 / 0 per cell
};

// An orthophoto upload (any GDAL raster of 3 bands in r, g, b order, values 0-255) placed
// on `site` as ReadDemFromBuffer places a DEM: copied when the grids agree, else warped
// (nearest). Same errors; INVALID_ARGUMENT for a band count other than 3.
[[nodiscard]] absl::StatusOr<OrthophotoRaster> ReadOrthophotoFromBuffer(
    std::span<const std::uint8_t> bytes, const SiteGrid& site, const DemReadOptions& options = {});

// Registers GDAL's drivers and resolves `crs` through PROJ's database, so that the first
// ReadDem of a long-running process does not pay for it. INVALID_ARGUMENT for a CRS that
// PROJ does not know.
[[nodiscard]] absl::Status WarmUpDemReader(const std::string& crs);

// Header information; same open errors as ReadDem.
[[nodiscard]] absl::StatusOr<DemInfo> InspectDem(const std::string& path);

}  // namespace digmap::io
