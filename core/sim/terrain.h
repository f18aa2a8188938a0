// Site terrain: the bare earth of the site and of each day (internal to digmap::sim).
#pragma once

#include <cstdint>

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

}  // namespace digmap::sim::internal
