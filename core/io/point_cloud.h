// Point-cloud ingest (PCD / PLY through PCL, LAS 1.2-1.4 by hand) rasterized onto the site.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/grid/raster.h"
#include "core/grid/site_grid.h"

namespace digmap::io {

// A point in world coordinates of the site CRS [m]; float64 (world x ~ 4e5).
struct Point3d {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

enum class PointCloudFormat { kPcd, kPly, kLas };

struct PointCloudOptions {
  std::int64_t max_points = 2'000'000'000;      // RESOURCE_EXHAUSTED above (header count)
  std::int64_t max_site_cells = 1'000'000'000;  // RESOURCE_EXHAUSTED above

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;
};

struct PointCloudRaster {
  // Layers "max", "min", "mean" [m] and "count" (points per cell, 0 where none; the height
  // layers are NaN there).
  LayeredRaster raster;
  std::int64_t points_read = 0;
  std::int64_t points_on_grid = 0;  // inside the site grid, finite
};

// .pcd / .ply / .las (case-insensitive); INVALID_ARGUMENT otherwise (.laz: UNIMPLEMENTED).
[[nodiscard]] absl::StatusOr<PointCloudFormat> PointCloudFormatFromPath(const std::string& path);

// Loads all points. Coordinates are taken to be in the site CRS (no CRS is read from the
// file). PCD/PLY x/y/z fields may be float32 or float64. LAS: versions 1.2-1.4, point
// formats 0-10, uncompressed; scale and offset applied.
// Errors: NOT_FOUND (no file); INVALID_ARGUMENT (unreadable, truncated, no x/y/z, empty);
// UNIMPLEMENTED (compressed LAS/LAZ, other LAS versions); RESOURCE_EXHAUSTED (max_points).
[[nodiscard]] absl::StatusOr<std::vector<Point3d>> LoadPointCloud(
    const std::string& path, PointCloudFormat format, const PointCloudOptions& options = {});

// Rasterizes points onto `site` (a point on a cell edge belongs to the cell east / south).
// INVALID_ARGUMENT when no finite point falls on the grid.
[[nodiscard]] absl::StatusOr<PointCloudRaster> RasterizePoints(
    std::span<const Point3d> points, const SiteGrid& site, const PointCloudOptions& options = {});

// LoadPointCloud + RasterizePoints; LAS is streamed without holding all points.
[[nodiscard]] absl::StatusOr<PointCloudRaster> ReadPointCloud(
    const std::string& path, const SiteGrid& site, const PointCloudOptions& options = {});

// Same from bytes in memory (an upload). PCD / PLY go through a private temporary file
// (PCL reads files only); LAS is parsed in place.
[[nodiscard]] absl::StatusOr<PointCloudRaster> ReadPointCloudFromBuffer(
    std::span<const std::uint8_t> bytes, PointCloudFormat format, const SiteGrid& site,
    const PointCloudOptions& options = {});

}  // namespace digmap::io
