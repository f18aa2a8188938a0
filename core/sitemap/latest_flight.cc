// The latest flight's views.
#include "core/sitemap/latest_flight.h"

#include <cmath>

#include "core/common/status_macros.h"
#include "core/common/surface_class.h"
#include "core/ground/dem_layers.h"
#include "core/ground/ground.h"

namespace digmap::sitemap {

absl::StatusOr<const Layer*> TopSurface(const LayeredRaster& layers) {
  DIGMAP_ASSIGN_OR_RETURN(const ground::DemLayers dem, ground::ResolveDemLayers(layers));
  return dem.top;
}

absl::StatusOr<Layer> HeightAboveGround(const LayeredRaster& layers) {
  DIGMAP_ASSIGN_OR_RETURN(const Layer* ground, layers.Get(layers::kGround));
  DIGMAP_ASSIGN_OR_RETURN(const Layer* top, TopSurface(layers));
  // The stored ground is already the day's ground where it has one, else the fused one.
  Layer hag;
  DIGMAP_RETURN_IF_ERROR(ground::ComputeHeightAboveGround(*top, *ground, *ground, hag));
  return hag;
}

absl::StatusOr<LatestFlight> MakeLatestFlight(std::int64_t flight_id, const LayeredRaster& layers,
                                              std::vector<Detection> detections) {
  LatestFlight latest;
  latest.flight_id = flight_id;
  DIGMAP_ASSIGN_OR_RETURN(const Layer* ground, layers.Get(layers::kGround));
  DIGMAP_ASSIGN_OR_RETURN(const Layer* top, TopSurface(layers));
  latest.elevation = *top;
  DIGMAP_ASSIGN_OR_RETURN(latest.height_above_ground, HeightAboveGround(layers));
  latest.slope_deg = plan::SmoothedSlopeDegrees(*ground, layers.grid().cell_size);
  if (auto surface = layers.Get(layers::kSurface); surface.ok()) latest.surface = **surface;
  latest.detections = std::move(detections);
  return latest;
}

plan::ObstacleInputs ObstacleInputsOf(const LatestFlight& latest) {
  plan::ObstacleInputs inputs;
  inputs.objects = &latest.height_above_ground;
  inputs.object_threshold = kObjectHeightM;
  inputs.slope_deg = &latest.slope_deg;
  if (!latest.surface.empty()) {
    inputs.surface = &latest.surface;
    inputs.road_class = static_cast<float>(ToIndex(SurfaceClass::kRoad));
  }
  return inputs;
}

absl::StatusOr<plan::CostmapParams> VehicleCostmapParams(double width_m, double margin_m,
                                                         double max_slope_deg,
                                                         double semantic_weight) {
  plan::CostmapParams params;
  params.inflation_radius_m = 0.5 * width_m + margin_m;
  params.max_slope_deg = max_slope_deg;
  if (semantic_weight < 0) {
    params.semantic_weight = 0.0;
  } else if (semantic_weight > 0) {
    params.semantic_weight = semantic_weight;
  }
  if (!std::isfinite(semantic_weight) || params.semantic_weight > 1000) {
    return absl::InvalidArgumentError("semantic_weight must be finite and at most 1000");
  }
  return params;
}

}  // namespace digmap::sitemap
