// Site terrain: the bare earth of the site and of each day (internal to digmap::sim).
#pragma once

#include <cstdint>
#include <vector>

#include "core/grid/layer.h"
#include "core/grid/site_grid.h"
#include "core/sim/layout.h"
#include "core/sim/site_simulator.h"

namespace digmap::sim::internal {

// Classic terrain (terrain_family 0): 20-60 m base, a grade of up to 1.5 %, separable
// undulation, the layout's pits and embankments; every slope < 30 deg. Resets `terrain` to
// the grid.
void FillClassicTerrain(const SimConfig& cfg, const SiteGrid& grid, const LayoutData& lay,
                        Layer* terrain);

// Classic ground of day `day`: `terrain` + mud (+-2.5 cm, new every day) + road ruts (3-9 cm)
// + pit progress. Sets kFlagRoad in `flags` (rows x cols) on road cells.
void FillClassicDayGround(const SimConfig& cfg, const SiteGrid& grid, const Layer& terrain,
                          const LayoutData& lay, int day, Layer* ground, std::uint8_t* flags);

// The terrain of a family site (terrain families >= 1), drawn at Create().
struct TerrainPlan {
  int family = 0;
};

// Ground of day `day` of a family terrain: bare earth (no objects) [m]. Sets kFlagRoad in
// `flags` on road cells.
void FillFamilyDayGround(const SimConfig& cfg, const SiteGrid& grid, const Layer& terrain,
                         const LayoutData& lay, const TerrainPlan& plan, int day, Layer* ground,
                         std::uint8_t* flags);

// One earthwork on one day, as the object placement sees it (local metres).
struct EarthworkState {
  enum class Type : std::uint8_t { kPit, kFill, kStrip };
  Type type = Type::kPit;
  AreaFrame outer;     // pit rim / fill toe / strip extent
  double depth = 0.0;  // pit: floor below the rim; fill: top above the toe; strip: 0 [m]
  double run = 0.0;    // horizontal width of the banks [m]
};

// The classic earthworks of day `day` (terrain family 0): the layout's pits, deepening, and
// its embankments (as fills that do not grow).
[[nodiscard]] std::vector<EarthworkState> ClassicEarthworks(const LayoutData& lay, int day);

}  // namespace digmap::sim::internal
