// Object extraction (paper III-B): points above the ground, 8-connected grid clusters.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"
#include "core/grid/site_grid.h"
#include "core/ground/dem_layers.h"

namespace digmap::segment {

struct ClusterParams {
  double min_height_m = 0.5;  // [m] object points are more than this above ground
  int min_cluster_cells = 1;  // smaller clusters are dropped (paper: none dropped)
  // Alternate-row (3-band) DEMs: a single-value row carries only the mean, which hides thin
  // objects (fences, poles, booms), so their full-row runs do not touch. When set, runs two
  // rows apart across a single-value row are joined when their columns come within 2 (the
  // two-row analogue of diagonal contact). Off by default: the paper joins grid neighbours only.
  bool bridge_single_value_rows = false;
  std::int64_t max_clusters = 1 << 22;  // RESOURCE_EXHAUSTED above this (absurd input)

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;
};

// One DEM point of an object: a height value of `cell` (paper: one point per value).
struct ObjectPoint {
  CellIndex cell;
  float height = 0.0f;  // above ground [m]
};

// An 8-connected set of grid cells holding object points.
struct Cluster {
  std::vector<CellIndex> cells;     // row-major order (north first), each once
  std::vector<ObjectPoint> points;  // grouped by cell in `cells` order; within a cell in
                                    // the order top, mean, lowest (see CellPointValues)
  float max_height = 0.0f;          // [m] above ground
};

// Reusable buffers (run lists, union-find). Not thread-safe.
struct ClusterWorkspace {
  struct Run {
    std::int32_t row = 0;
    std::int32_t c0 = 0;  // first column
    std::int32_t c1 = 0;  // last column (inclusive)
  };
  std::vector<Run> runs;
  std::vector<std::int32_t> row_start;
  std::vector<std::int32_t> parent;
  std::vector<std::int32_t> cluster_of_root;
  std::vector<std::uint8_t> single_row;
};

// The clusters of one day. A cell is an object cell when its top value is more than
// min_height_m above ground (height_above_ground is top - ground, see
// ground::ComputeHeightAboveGround); its points are its distinct DEM values more than
// min_height_m above the ground (ground = top - height_above_ground). Clusters are the
// 8-connected components of object cells, ordered by their first cell (row-major).
// INVALID_ARGUMENT for bad params or sizes; RESOURCE_EXHAUSTED beyond max_clusters;
// CANCELLED / DEADLINE_EXCEEDED from `cancel`.
[[nodiscard]] absl::StatusOr<std::vector<Cluster>> ExtractClusters(
    const ground::DemLayers& dem, const Layer& height_above_ground, const ClusterParams& params,
    ClusterWorkspace& workspace, const CancelToken& cancel = CancelToken());

// Convenience form on a LayeredRaster (resolved with ground::ResolveDemLayers).
[[nodiscard]] absl::StatusOr<std::vector<Cluster>> ExtractClusters(
    const LayeredRaster& dem, const Layer& height_above_ground,
    const ClusterParams& params = ClusterParams(), const CancelToken& cancel = CancelToken());

}  // namespace digmap::segment
