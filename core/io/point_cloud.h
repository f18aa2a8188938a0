// Point-cloud ingest (PCD, PLY and LAS 1.2-1.4, read by hand) rasterized onto the site.
#pragma once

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

// A point in world coordinates [m]; float64 (world x ~ 4e5).
struct Point3d {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

enum class PointCloudFormat { kPcd, kPly, kLas };

struct PointCloudOptions {
  // RESOURCE_EXHAUSTED above these, from the header's declared count (before allocating).
  std::int64_t max_points = 2'000'000'000;
  std::int64_t max_site_cells = 1'000'000'000;
  // The CRS of the cloud's coordinates when the file names none (PCD never does; PLY in a
  // "comment crs ..." line; LAS in its GeoTIFF-key or WKT record): an EPSG code or WKT
  // (ValidateInputCrs). Empty and none in the file: the coordinates are taken to be in the
  // site CRS when they plausibly are (see min_site_coverage), else INVALID_ARGUMENT saying
  // where the points lie and to give the CRS.
  std::string crs;
  // Share of the site's area that the bounding box of the points on the grid must cover
  // [0, 1]; below it the cloud is INVALID_ARGUMENT (how much it covers, where it lies).
  double min_site_coverage = 0.1;

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;
};

struct PointCloudRaster {
  // Layers "max", "min", "mean" [m] and "count" (points per cell, 0 where none; the height
  // layers are NaN there).
  LayeredRaster raster;
  std::int64_t points_read = 0;
  std::int64_t points_on_grid = 0;  // inside the site grid, finite
  std::string source_crs;           // the CRS the points were transformed from; "" = site's
};

// .pcd / .ply / .las (case-insensitive); INVALID_ARGUMENT otherwise (.laz: UNIMPLEMENTED,
// with what to convert it with).
[[nodiscard]] absl::StatusOr<PointCloudFormat> PointCloudFormatFromPath(const std::string& path);

// Loads all points as the file stores them (no CRS applied). PCD (ascii, binary,
// binary_compressed) and PLY (ascii, binary little / big endian) x/y/z may be any scalar
// type; LAS: versions 1.2-1.4, point formats 0-10, uncompressed; scale and offset applied.
// Errors: NOT_FOUND (no file); INVALID_ARGUMENT (unreadable, truncated, no x/y/z, empty);
// UNIMPLEMENTED (compressed LAS/LAZ, other LAS versions); RESOURCE_EXHAUSTED (max_points).
[[nodiscard]] absl::StatusOr<std::vector<Point3d>> LoadPointCloud(
    const std::string& path, PointCloudFormat format, const PointCloudOptions& options = {});

// Rasterizes points in the site CRS onto `site` (a point on a cell edge belongs to the cell
// east / south). INVALID_ARGUMENT when no finite point falls on the grid; no coverage check.
[[nodiscard]] absl::StatusOr<PointCloudRaster> RasterizePoints(
    std::span<const Point3d> points, const SiteGrid& site, const PointCloudOptions& options = {},
    const CancelToken& cancel = CancelToken());

// Reads a file onto `site`, streaming (the points are never all held): the file's CRS or
// options.crs transformed to the site's, then the coverage check. Errors as LoadPointCloud
// and RasterizePoints, FAILED_PRECONDITION when no transformation to the site CRS exists,
// CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::StatusOr<PointCloudRaster> ReadPointCloud(
    const std::string& path, const SiteGrid& site, const PointCloudOptions& options = {},
    const CancelToken& cancel = CancelToken());

// Same from bytes in memory (an upload); messages name the format, never a path.
[[nodiscard]] absl::StatusOr<PointCloudRaster> ReadPointCloudFromBuffer(
    std::span<const std::uint8_t> bytes, PointCloudFormat format, const SiteGrid& site,
    const PointCloudOptions& options = {}, const CancelToken& cancel = CancelToken());

}  // namespace digmap::io
