// Uploaded flight files by format.
#include "core/io/flight_input.h"

#include "core/common/status_macros.h"
#include "core/io/dem_reader.h"
#include "core/io/point_cloud.h"

namespace digmap::io {

absl::StatusOr<LayeredRaster> ReadFlightInput(std::span<const std::uint8_t> bytes,
                                              InputFormat format, const SiteGrid& grid,
                                              const FlightInputOptions& options,
                                              const CancelToken& cancel) {
  PointCloudFormat cloud_format = PointCloudFormat::kPcd;
  switch (format) {
    case InputFormat::kGeoTiff: {
      DemReadOptions opts;
      opts.max_source_cells = options.max_source_cells;
      opts.max_site_cells = grid.num_cells();
      opts.crs = options.crs;
      return ReadDemFromBuffer(bytes, grid, opts, cancel);
    }
    case InputFormat::kPcd:
      cloud_format = PointCloudFormat::kPcd;
      break;
    case InputFormat::kPly:
      cloud_format = PointCloudFormat::kPly;
      break;
    case InputFormat::kLas:
      cloud_format = PointCloudFormat::kLas;
      break;
  }
  PointCloudOptions opts;
  opts.max_site_cells = grid.num_cells();
  opts.crs = options.crs;
  DIGMAP_ASSIGN_OR_RETURN(auto cloud,
                          ReadPointCloudFromBuffer(bytes, cloud_format, grid, opts, cancel));
  cloud.raster.Remove(layers::kCount);
  return std::move(cloud.raster);
}

}  // namespace digmap::io
