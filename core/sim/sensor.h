// LiDAR sensor models: from the true surface of a day to its DEM (internal to digmap::sim).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "core/grid/layer.h"
#include "core/grid/site_grid.h"
#include "core/sim/layout.h"
#include "core/sim/site_simulator.h"

namespace digmap::sim::internal {

// Buffers of the classic sensor pass (sensor_family 0), all rows x cols of the grid.
struct ClassicSensorIo {
  Layer* max = nullptr;   // in: object height above ground (max / min / mean of 5 sub-samples)
  Layer* min = nullptr;   // [m]; out: the DEM's max / min / mean [m] (odd rows: one value in
  Layer* mean = nullptr;  // all three), NaN where no return
  const Layer* ground = nullptr;   // the day's true ground [m]
  const Layer* terrain = nullptr;  // the site's terrain (the ortho darkens mud by the difference)
  const std::int32_t* owner = nullptr;           // object index per cell, -1 for ground
  const std::uint8_t* flags = nullptr;           // kFlag* per cell
  std::vector<std::uint8_t>* rgb = nullptr;      // ortho (empty: none); ground cells coloured
  std::vector<std::uint8_t>* surface = nullptr;  // ortho surface classes of ground cells
  const std::vector<std::pair<std::int64_t, float>>* blooms = nullptr;  // (cell, height) halos
};

// The classic sensor: 3 cm range noise, max/min/mean spread on even rows, one value on odd
// rows, halos (blooms) beside object edges, 0.3 % scattered dropouts, shadow and puddle
// cells, a ragged border band; colours the orthophoto's ground cells.
void ClassicSensorPass(const SimConfig& cfg, const SiteGrid& grid, const LayoutData& lay, int day,
                       const ClassicSensorIo& io);

}  // namespace digmap::sim::internal
