// PCL's approximate progressive morphological ground filter on a DEM (the outside baseline).
#pragma once

#include <cstdint>
#include <vector>

#include "core/grid/layer.h"

namespace digmap::bench {

struct ApmfParams {
  double cell_size = 0.25;         // [m]
  int max_window_cells = 65;       // largest object to remove ~ 16 m
  float slope = 0.3f;              // terrain slope allowance [m/m]
  float initial_distance = 0.15f;  // [m]
  float max_distance = 2.5f;       // [m]
};

// Runs pcl::ApproximateProgressiveMorphologicalFilter<PointXYZ> on one point per valid cell of
// `surface` (cell centre in local metres, height) with one thread. Returns 1 for ground cells.
[[nodiscard]] std::vector<std::uint8_t> RunApmf(const Layer& surface, const ApmfParams& params);

}  // namespace digmap::bench
