// GeoTIFF DEM and orthophoto ingest onto the site grid (writing: core/export).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/grid/raster.h"
#include "core/grid/site_grid.h"

namespace digmap::io {

enum class Resampling {
  kNearest,  // keeps measured values (and the alternate-row format on an aligned grid)
  kBilinear,
  kAverage,
};

// Plausibility of the heights read, checked after units, scale and offset are applied (so
// that a centimetre DEM read as metres is refused in milliseconds instead of producing
// thousands of detections in minutes). INVALID_ARGUMENT with what the values look like.
struct HeightCheck {
  bool enabled = true;
  double min_height_m = -1000.0;  // lowest plausible height [m] (Dead Sea shore: -430 m)
  double max_height_m = 9000.0;   // highest plausible height [m]
  double max_relief_m = 1000.0;   // p99.9 - p0.1 of the site's heights [m]
  // Integer DEMs only: the height step (|scale| x unit) must not exceed this [m] (objects are
  // found from 0.5 m up: 1 m steps make every terrain step an object).
  double max_integer_step_m = 0.1;
  // Integer DEMs only: of the neighbouring cell pairs whose heights differ, at most this
  // share may rise more than 60 degrees (cm read as m: ~all of them).
  double max_steep_share = 0.3;
};

struct DemReadOptions {
  // Limits against absurd inputs (RESOURCE_EXHAUSTED above them), checked on the header
  // before any pixel is read or any buffer of that size allocated.
  std::int64_t max_source_cells = 1'000'000'000;           // rows x cols of the file
  std::int64_t max_site_cells = 1'000'000'000;             // rows x cols of the target site grid
  std::int64_t max_block_bytes = std::int64_t{256} << 20;  // one TIFF tile or strip, decoded
  // Declared pixel bytes (rows x cols x bands x sample size) per byte of the file; above it
  // the file is INVALID_ARGUMENT (DEFLATE cannot exceed ~1032:1; a small file claiming a
  // huge raster is a decompression bomb). Files declaring at most 64 MiB are exempt.
  double max_compression_ratio = 4096.0;
  Resampling resampling = Resampling::kNearest;  // used only when warping
  // The CRS of a file that names none (EPSG code or WKT; ValidateInputCrs). Empty: such a
  // file is FAILED_PRECONDITION unless assume_site_crs.
  std::string crs;
  // A file without a CRS (and no `crs`) is taken to be in the site CRS.
  bool assume_site_crs = false;
  // Share of the site's cells that must get a height [0, 1]; below it the file is
  // INVALID_ARGUMENT with how much it covers and where it lies. 0 accepts any overlap.
  double min_site_coverage = 0.1;
  // Unit of the height values, overriding the file's: "m", "cm", "mm", "dm", "ft", "us-ft"
  // (and their long names). Empty: the band's unit (GDAL unit type: the GeoTIFF's
  // GDAL_METADATA UNITTYPE, else its vertical CRS's unit), metres when it declares none.
  std::string height_unit;
  HeightCheck height_check;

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
  std::string data_type;  // of band 1, GDAL's name ("Float32", "Int16", ...)
  std::string unit;       // of band 1 as declared ("" = none)
  double scale = 1.0;     // of band 1
  double offset = 0.0;    // of band 1
};

// Reads a GeoTIFF DEM (or COG; no other format) onto `site`. 1 band -> layer "elevation";
// 3 bands -> layers "max", "min", "mean" (band order, or band descriptions "max"/"min"/"mean"
// when all three are set; the paper's alternate-row format passes through unchanged).
// Nodata values, masked pixels and NaN become NaN; GDAL scale and offset are applied and
// heights converted to metres from their unit (DemReadOptions::height_unit). When CRS
// (horizontal part), origin or cell size differ from the site's, the file is warped with
// GDALWarp onto the site grid (into NaN-filled buffers); otherwise the overlapping window is
// copied as is. Cells of the site the file does not cover are NaN.
// The file's bytes alone are read: no sidecar (.aux.xml, .ovr, world file), no other file or
// URL named inside it.
// Errors: NOT_FOUND (no such file); INVALID_ARGUMENT (empty file, not a GeoTIFF, zero size,
// band count other than 1 or 3, bad site grid, less than min_site_coverage of the site
// covered, an unknown height unit, implausible heights); FAILED_PRECONDITION (no
// geotransform = not georeferenced; no CRS without `crs` / assume_site_crs; no transformation
// between the file's CRS and the site's); RESOURCE_EXHAUSTED (beyond the limits);
// CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::StatusOr<LayeredRaster> ReadDem(const std::string& path, const SiteGrid& site,
                                                    const DemReadOptions& options = {},
                                                    const CancelToken& cancel = CancelToken());

// Same from bytes in memory (an upload). Messages call it "DEM upload" and name no path.
[[nodiscard]] absl::StatusOr<LayeredRaster> ReadDemFromBuffer(
    std::span<const std::uint8_t> bytes, const SiteGrid& site, const DemReadOptions& options = {},
    const CancelToken& cancel = CancelToken());

// An RGB orthophoto on the site grid: rows x cols x 3 bytes (r, g, b), row 0 north, and
// per cell whether the file covers it (uncovered cells are black).
struct OrthophotoRaster {
  int rows = 0;
  int cols = 0;
  std::vector<std::uint8_t> rgb;
  std::vector<std::uint8_t> covered;  // 1 / 0 per cell
};

// An orthophoto upload (GeoTIFF / COG) placed on `site` as ReadDemFromBuffer places a DEM:
// copied when the grids agree, else warped (nearest). Accepted: 3 bands r, g, b; 4 bands
// r, g, b, alpha (band 4's colour interpretation alpha; alpha 0 = no data); 1 band with a
// colour table (palette; the band's nodata index and entries with alpha 0 = no data; TIFF
// palettes carry no alpha). Values are 0-255 (other sample
// types are clamped). Nodata values and GDAL masks mark cells uncovered. min_site_coverage
// does not apply (an orthophoto may show part of the site); no overlap at all is
// INVALID_ARGUMENT. Same errors otherwise; INVALID_ARGUMENT for any other band layout.
[[nodiscard]] absl::StatusOr<OrthophotoRaster> ReadOrthophotoFromBuffer(
    std::span<const std::uint8_t> bytes, const SiteGrid& site, const DemReadOptions& options = {},
    const CancelToken& cancel = CancelToken());

// Registers GDAL's drivers and resolves `crs` through PROJ's database, so that the first
// ReadDem of a long-running process does not pay for it. INVALID_ARGUMENT for a CRS that
// PROJ does not know.
[[nodiscard]] absl::Status WarmUpDemReader(const std::string& crs);

// Header information; same open errors as ReadDem.
[[nodiscard]] absl::StatusOr<DemInfo> InspectDem(const std::string& path);

// Metres per unit of a height unit name ("m", "metre", "cm", "mm", "ft", "foot",
// "US survey foot", ...; case-insensitive); INVALID_ARGUMENT listing the known names.
[[nodiscard]] absl::StatusOr<double> MetresPerHeightUnit(const std::string& unit);

}  // namespace digmap::io
