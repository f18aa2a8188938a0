// A flight's uploaded file by its format: GeoTIFF DEMs and point clouds, decoded onto the
// site grid as one layered raster.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/common/input_format.h"
#include "core/grid/raster.h"
#include "core/grid/site_grid.h"

namespace digmap::io {

struct FlightInputOptions {
  std::int64_t max_source_cells = std::int64_t{1} << 28;  // GeoTIFF rows x cols limit
  // CRS of the file's coordinates when the file names none (EPSG code or WKT; "" = none):
  // DemReadOptions::crs, PointCloudOptions::crs.
  std::string crs;
};

// Decodes an upload onto `grid`: a GeoTIFF with ReadDemFromBuffer (layers "elevation" or
// "max"/"min"/"mean"), a point cloud with ReadPointCloudFromBuffer (layers "max", "min",
// "mean"; the point count per cell is dropped). Errors of those readers (CANCELLED or
// DEADLINE_EXCEEDED from `cancel`).
[[nodiscard]] absl::StatusOr<LayeredRaster> ReadFlightInput(
    std::span<const std::uint8_t> bytes, InputFormat format, const SiteGrid& grid,
    const FlightInputOptions& options = {}, const CancelToken& cancel = CancelToken());

}  // namespace digmap::io
