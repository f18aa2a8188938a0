// What the newest flight of a site says about free space, for parking, paths and rendering.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"
#include "core/objects/detection.h"
#include "core/plan/costmap.h"

namespace digmap::sitemap {

// Cells at least this high above ground are objects for the costmap [m] (perception's
// object threshold).
inline constexpr float kObjectHeightM = 0.5f;

struct LatestFlight {
  std::int64_t flight_id = 0;  // the caller's id of the flight these layers came from
  Layer height_above_ground;   // [m]; object cells are >= kObjectHeightM
  Layer slope_deg;             // ground inclination [deg] (plan::SmoothedSlopeDegrees)
  Layer elevation;             // top surface [m], for rendering
  // From the orthophoto, when the flight had one (else empty): SurfaceClass per cell (NaN:
  // unknown).
  Layer surface;
  std::vector<Detection> detections;
};

// The top surface of a flight's layers: "max" of a three-band DEM, else "elevation"
// (ground::ResolveDemLayers). INVALID_ARGUMENT when it has neither.
[[nodiscard]] absl::StatusOr<const Layer*> TopSurface(const LayeredRaster& layers);

// Height above ground of a flight's stored layers: the top surface minus layers::kGround
// (ground::ComputeHeightAboveGround with the stored ground). NOT_FOUND when the ground is
// missing; INVALID_ARGUMENT as TopSurface.
[[nodiscard]] absl::StatusOr<Layer> HeightAboveGround(const LayeredRaster& layers);

// The views of flight `flight_id` from its layers (DEM + layers::kGround, optionally
// layers::kSurface) and detections. Errors as HeightAboveGround.
[[nodiscard]] absl::StatusOr<LatestFlight> MakeLatestFlight(std::int64_t flight_id,
                                                            const LayeredRaster& layers,
                                                            std::vector<Detection> detections);

// The costmap inputs of the latest flight: objects above kObjectHeightM, its slopes, and
// its roads when it has surface classes. Pointers into `latest`.
[[nodiscard]] plan::ObstacleInputs ObstacleInputsOf(const LatestFlight& latest);

// Costmap parameters for a vehicle `width_m` wide that keeps `margin_m` free around it and
// drives on ground up to `max_slope_deg`: inflation = half the width + the margin.
// `semantic_weight`: 0 = plan::CostmapParams' default, < 0 = obstacles only, else as given.
// INVALID_ARGUMENT when it is not finite or above 1000.
[[nodiscard]] absl::StatusOr<plan::CostmapParams> VehicleCostmapParams(double width_m,
                                                                       double margin_m,
                                                                       double max_slope_deg,
                                                                       double semantic_weight);

}  // namespace digmap::sitemap
