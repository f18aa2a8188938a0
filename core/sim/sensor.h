// LiDAR sensor models: from the true surface of a day to its DEM (internal to digmap::sim).
#pragma once

#include <array>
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

// The flight and product of one day.
struct LidarParams {
  // Flight: parallel strips at `heading` [rad], flown alternately in both directions.
  double heading = 0.0;
  double altitude = 60.0;     // [m] above the site's mean ground
  double half_angle = 0.6;    // scan half angle [rad] (line scanner across the track)
  double side_overlap = 0.3;  // share of a swath covered by the next strip
  double strip_offset = 0.0;  // [0, 1): phase of the strip pattern across the site
  double speed = 8.0;         // [m/s]
  double density = 100.0;     // pulses per m^2 over the site (overlap included)
  // Attitude and altitude wobble: amplitudes and periods.
  double roll_amp = 0.005, pitch_amp = 0.005, yaw_amp = 0.003;  // [rad]
  double alt_amp = 0.5, drift_amp = 0.3;                        // [m]
  double wobble_period = 5.0;                                   // [s]
  // Returns.
  double range_sigma = 0.03;     // [m] along the ray
  double strip_bias = 0.02;      // [m] 1-sigma per-strip offset (x, y, z)
  double divergence = 0.0005;    // beam divergence [rad] (footprint at the ground)
  double pulse_loss = 0.02;      // random share of pulses without a return
  double water_loss = 0.95;      // on puddles
  double multipath_rate = 1e-5;  // per pulse: a return 5-60 m above the ground
  double flying_rate = 2e-5;     // per pulse: a return 1-20 m above the ground
  // Product.
  bool one_band = false;
  bool one_band_max = false;  // 1 band: max of the returns (else their mean)
  SimConfig::OddRows odd_rows = SimConfig::OddRows::kMean;
  bool gap_fill = false;
  std::uint64_t seed = 1;
};

// The parameters of day `day` for cfg.sensor_family (>= 1): the platform and product are
// drawn per site, the flight per day; cfg's sensor overrides win.
[[nodiscard]] LidarParams DrawLidarParams(const SimConfig& cfg, const LayoutData& lay, int day);

// An airborne return (multipath, bird, flying point) and the cell it fell into.
struct LidarArtefact {
  CellIndex cell;
  float height = 0.0f;  // of the return above the ground [m]
  bool multipath = false;
};

struct LidarOutput {
  Layer* max = nullptr;   // out: the product per cell [m], NaN where no return. 3 bands: max /
  Layer* min = nullptr;   // min / mean (odd rows per LidarParams::odd_rows); 1 band: `mean`
  Layer* mean = nullptr;  // holds it (max or mean of the returns).
  std::vector<LidarArtefact> artefacts;
  std::int64_t pulses = 0, returns = 0;
  std::vector<std::array<float, 3>>* points = nullptr;  // optional: every return (local x, y, z)
};

// Line-scanning airborne LiDAR: each pulse is ray-cast against the fine surface (ground and
// object tops at cell / 2) so walls and roofs occlude; beams straddling height edges give mixed
// returns; range noise along the ray, per-strip bias, pulse loss, dropouts on water and dark
// objects, airborne artefacts; the returns binned into cells, then the product (3 bands with
// an odd-row mode or 1 band, optionally gap-filled).
void RunLidar(const LidarParams& params, const LidarInput& in, LidarOutput* out);

// Ground colours of the orthophoto (soil, gravel road, grass border; mud darkens, slopes
// shade) and their surface classes, on cells without an object (owner < 0).
void RenderOrthoGround(const SimConfig& cfg, const SiteGrid& grid, const LayoutData& lay, int day,
                       const Layer& ground, const Layer& terrain, const std::uint8_t* flags,
                       const std::int32_t* owner, std::vector<std::uint8_t>* rgb,
                       std::vector<std::uint8_t>* surface);

}  // namespace digmap::sim::internal
