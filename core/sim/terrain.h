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

// One earthwork on one day, as the object placement sees it (local metres).
struct EarthworkState {
  enum class Type : std::uint8_t { kPit, kFill, kStrip };
  Type type = Type::kPit;
  AreaFrame outer;     // pit rim / fill toe / strip extent
  double depth = 0.0;  // pit: floor below the rim; fill: top above the toe; strip: 0 [m]
  double run = 0.0;    // horizontal width of the banks [m]
};

// The terrain of a family site (terrain families >= 1), drawn at Create() (local metres).
struct TerrainPlan {
  int family = 0;
  Layer base;  // static bare earth: elevation, tilt, bumps, terraces, micro-relief, roads [m]
  double cell_size = 0.25;              // [m]
  double rut_lo = 0.02, rut_hi = 0.06;  // daily rut depth range [m]
  double mud_amp = 0.02;                // daily mud noise amplitude [m]
  double mud_lattice = 4.0;             // [m]
  double road_width = 6.0;              // [m]
  // Excavations: floor depth0 + rate * (day - first_day) below the rim (at most max_depth),
  // banks at tan_bank, an access ramp of grade ramp_grade and width ramp_width from the middle
  // of side ramp_side (0 +u, 1 -u, 2 +v, 3 -v). Backfilled (depth 0, a few cm of unevenness)
  // after last_day.
  struct Pit {
    AreaFrame f;
    double depth0 = 1.0, rate = 0.1, tan_bank = 0.5, max_depth = 3.0;
    int first_day = 0, last_day = 1 << 30;
    int ramp_side = 0;
    double ramp_width = 5.0, ramp_grade = 0.12;
    std::uint64_t seed = 0;
    double cos_yaw = 1.0, sin_yaw = 0.0;
  };
  // Fills: top h0 + rate * day above the original ground (at most max_height), sides tan_side.
  struct Fill {
    AreaFrame f;
    double h0 = 0.5, rate = 0.1, tan_side = 0.5, max_height = 3.0;
    double cos_yaw = 1.0, sin_yaw = 0.0;
  };
  // Regraded strips: graded to the plane z0 + gu u + gv v (strip frame) behind a front that
  // advances from u = -hl to +hl over the days (front0 + speed * day).
  struct Strip {
    AreaFrame f;
    double z0 = 0.0, gu = 0.0, gv = 0.0, front0 = 0.0, speed = 5.0;
    double cos_yaw = 1.0, sin_yaw = 0.0;
  };
  std::vector<Pit> pits;
  std::vector<Fill> fills;
  std::vector<Strip> strips;
};

// Draws the terrain of cfg.terrain_family (>= 1) for the layout and sets `terrain` (the site's
// bare earth on day 0, without mud and ruts).
[[nodiscard]] TerrainPlan PlanFamilyTerrain(const SimConfig& cfg, const SiteGrid& grid,
                                            const LayoutData& lay, Layer* terrain);

// The earthworks' change of the bare earth at local (x, y) on day `day` [m] (< 0 dug, > 0
// filled or graded up), relative to TerrainPlan::base.
[[nodiscard]] double EarthworkDelta(const TerrainPlan& plan, int day, double x, double y);

// The earthworks of day `day` for the object placement.
[[nodiscard]] std::vector<EarthworkState> FamilyEarthworks(const TerrainPlan& plan, int day);

// Ground of day `day` of a family terrain: bare earth (no objects) [m]. Sets kFlagRoad in
// `flags` on road cells.
void FillFamilyDayGround(const SimConfig& cfg, const SiteGrid& grid, const Layer& terrain,
                         const LayoutData& lay, const TerrainPlan& plan, int day, Layer* ground,
                         std::uint8_t* flags);

// The classic earthworks of day `day` (terrain family 0): the layout's pits, deepening, and
// its embankments (as fills that do not grow).
[[nodiscard]] std::vector<EarthworkState> ClassicEarthworks(const LayoutData& lay, int day);

}  // namespace digmap::sim::internal
