// Which layers of a day's DEM raster serve as top surface, ground candidate and points.
#pragma once

#include "absl/status/statusor.h"
#include "core/grid/layer.h"
#include "core/grid/raster.h"

namespace digmap::ground {

// Non-owning view on the height layers of one day's DEM. Pointers stay valid while the
// LayeredRaster lives and is not modified.
//
// - 3-band DEM (layers "max", "min", "mean", the paper's format; odd rows carry one value
//   copied to all three): top = max, lowest = min, mean = mean.
// - 1-band DEM (layer "elevation"): top = lowest = elevation, mean = nullptr.
// - A rasterized point cloud has max/min/mean (and count) and is treated as 3-band.
struct DemLayers {
  const Layer* top = nullptr;     // highest value per cell [m]; objects are measured on it
  const Layer* lowest = nullptr;  // lowest value per cell [m]; the ground candidate surface
  const Layer* mean = nullptr;    // mean per cell [m]; nullptr for 1-band DEMs

  [[nodiscard]] bool three_band() const { return mean != nullptr; }
  [[nodiscard]] int rows() const { return top->rows(); }
  [[nodiscard]] int cols() const { return top->cols(); }
};

// The DEM as points (paper III: each height value is one point at the cell centre): writes
// the distinct non-NaN values of cell (r, c), in the order top, mean, lowest, to `out` and
// returns how many (0..3). An odd row of the alternate-row format yields one point.
[[nodiscard]] inline int CellPointValues(const DemLayers& dem, int r, int c, float out[3]) {
  int n = 0;
  const float top = dem.top->at(r, c);
  if (!IsMissing(top)) out[n++] = top;
  if (dem.mean != nullptr) {
    const float mean = dem.mean->at(r, c);
    if (!IsMissing(mean) && (n == 0 || mean != out[0])) out[n++] = mean;
  }
  if (dem.lowest != dem.top) {
    const float low = dem.lowest->at(r, c);
    bool fresh = !IsMissing(low);
    for (int k = 0; k < n && fresh; ++k) fresh = low != out[k];
    if (fresh) out[n++] = low;
  }
  return n;
}

// Resolves the layers of `dem`. INVALID_ARGUMENT when it has neither max+min+mean nor
// elevation, or when the layers' sizes differ.
[[nodiscard]] absl::StatusOr<DemLayers> ResolveDemLayers(const LayeredRaster& dem);

}  // namespace digmap::ground
