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

// The true surface a line-scanning LiDAR sees (sensor families >= 1).
struct LidarInput {
  const SiteGrid* grid = nullptr;
  const Layer* ground = nullptr;            // the day's bare earth per cell [m]
  const float* fine_top = nullptr;          // (2 rows) x (2 cols): highest object top at each
                                            // fine sample (cell / 2) [m], kNoTop none
  const std::uint16_t* fine_own = nullptr;  // its object + 1, 0 none
  const std::uint8_t* flags = nullptr;      // per cell: kFlagPuddle = water (no return)
  std::vector<float> dropout;               // per object: share of returns lost
};

// An airborne return (multipath, bird, flying point) that raised a cell of the DEM.
struct LidarArtefact {
  CellIndex cell;
  float height = 0.0f;  // above the ground [m]
  bool multipath = false;
};

struct LidarOutput {
  Layer* max = nullptr;  // out: max / min / mean per cell [m], NaN where no return; 1 band:
  Layer* min = nullptr;  // `mean` holds the product (mean or max per the family)
  Layer* mean = nullptr;
  std::vector<LidarArtefact> artefacts;
  std::int64_t pulses = 0, returns = 0;
};

// Line-scanning airborne LiDAR of family cfg.sensor_family (>= 1) for day `day`: strips,
// scan, density, noise, occlusion by ray casting against the fine surface, dropouts, airborne
// artefacts, binning and the product format (sensor.cc and clients/sim/README.md).
void RunLidar(const SimConfig& cfg, const LayoutData& lay, int day, const LidarInput& in,
              LidarOutput* out);

// Ground colours of the orthophoto (soil, gravel road, grass border; mud darkens, slopes
// shade) and their surface classes, on cells without an object (owner < 0).
void RenderOrthoGround(const SimConfig& cfg, const SiteGrid& grid, const LayoutData& lay, int day,
                       const Layer& ground, const Layer& terrain, const std::uint8_t* flags,
                       const std::int32_t* owner, std::vector<std::uint8_t>* rgb,
                       std::vector<std::uint8_t>* surface);

}  // namespace digmap::sim::internal
