// Resolution of a DEM raster's layers into top / lowest / mean surfaces.
#include "core/ground/dem_layers.h"

namespace digmap::ground {

absl::StatusOr<DemLayers> ResolveDemLayers(const LayeredRaster& dem) {
  DemLayers out;
  if (dem.Has(layers::kMax) && dem.Has(layers::kMin) && dem.Has(layers::kMean)) {
    out.top = &dem.at(layers::kMax);
    out.lowest = &dem.at(layers::kMin);
    out.mean = &dem.at(layers::kMean);
  } else if (dem.Has(layers::kElevation)) {
    out.top = &dem.at(layers::kElevation);
    out.lowest = out.top;
  } else {
    return absl::InvalidArgumentError("DEM has neither layers max/min/mean nor layer elevation");
  }
  for (const Layer* l : {out.top, out.lowest, out.mean}) {
    if (l != nullptr && (l->rows() != out.top->rows() || l->cols() != out.top->cols())) {
      return absl::InvalidArgumentError("DEM layers differ in size");
    }
  }
  if (out.top->empty()) return absl::InvalidArgumentError("DEM is empty");
  return out;
}

}  // namespace digmap::ground
