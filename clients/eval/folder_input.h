// Reading flights with ground truth from a folder written by digmap-sim.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/grid/raster.h"
#include "core/pipeline/evaluation.h"

namespace digmap::eval {

struct FolderFlights {
  SiteGrid grid;
  std::vector<LayeredRaster> dems;
  std::vector<pipeline::FlightTruth> truths;
  // The true ground of each day (DIR/day_NN_ground.tif, 1 band, on the grid); an empty
  // layer where the folder has none.
  std::vector<Layer> true_grounds;
};

// DIR/site.json ("grid": crs, origin_x, origin_y, cell_size, rows, cols), then
// DIR/day_00.tif, DIR/day_00_truth.json (and day_00_ground.tif when present), day_01...
// until the first missing day. The truth
// footprint of an object is its cells_rle as written (the folder has no true ground, so,
// unlike the in-memory protocol, cells below 0.5 m are not removed). NOT_FOUND when the
// folder has no site.json or no day; INVALID_ARGUMENT for files that do not parse.
[[nodiscard]] absl::StatusOr<FolderFlights> ReadFolder(const std::string& dir);

}  // namespace digmap::eval
