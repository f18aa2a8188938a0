// A day of the family simulator (any family >= 1 or layout 2): seats the planned objects on the
// day's ground, rasterizes the true surface, derives the truth and runs the sensor (internal).
#pragma once

#include <vector>

#include "core/sim/layout.h"
#include "core/sim/placement.h"
#include "core/sim/site_simulator.h"
#include "core/sim/terrain.h"

namespace digmap::sim::internal {

// What Create() prepares for the family days.
struct FamilySite {
  std::vector<std::vector<Instance>> plan;         // objects of each day
  std::vector<std::vector<EarthworkState>> works;  // earthworks of each day
  TerrainPlan terrain;                             // terrain families >= 1
};

// The plane an object is seated on: z = z0 + gx (px - x) + gy (py - y) around its origin
// (x, y) [m].
struct SeatPlane {
  double z0 = 0.0, gx = 0.0, gy = 0.0;
};

// Ground height at local (x, y) [m], bilinear between cell centres (clamped at the border).
[[nodiscard]] float GroundAt(const Layer& ground, double cell_size, double x, double y);

// Least-squares plane through the ground under `footprint` (local metres; up to 400
// samples) for an object at (x, y). A rigid object is lifted by the 90th percentile of the
// ground above the plane (at most 0.15 m), so it rests on the high spots; a pile is not.
[[nodiscard]] SeatPlane FitSeat(const Layer& ground, double cell_size, const OrientedBox& footprint,
                                double x, double y, bool rigid);

// Fills `flight` with day `day`, reusing its buffers. Thread-safe (per-thread scratch).
void BuildFamilyDay(const SimConfig& cfg, const SiteTruth& site, const LayoutData& lay,
                    const FamilySite& fs, int day, DayFlight* flight);

}  // namespace digmap::sim::internal
