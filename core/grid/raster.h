// A layered raster: named float layers over one site grid (grid_map's idea, Eigen-free).
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"

namespace digmap {

// The layer schema: every layer name digmap reads or writes is defined here, once.
namespace layers {
// A DEM as uploaded: one band, or three (max, min, mean) like a rasterized point cloud.
inline constexpr std::string_view kElevation = "elevation";  // [m], one band DEM or mean
inline constexpr std::string_view kMax = "max";              // [m]
inline constexpr std::string_view kMin = "min";              // [m]
inline constexpr std::string_view kMean = "mean";            // [m]
inline constexpr std::string_view kCount = "count";          // points per cell
// What perception adds to a flight (digmapd stores them with the DEM's layers).
inline constexpr std::string_view kDayGround = "day_ground";  // this day's ground [m] (NaN off)
inline constexpr std::string_view kGround = "ground";  // day ground, else the fused one [m]
inline constexpr std::string_view kSurface = "surface";  // orthophoto SurfaceClass per cell
// Derived, never stored: top surface - ground.
inline constexpr std::string_view kHeightAboveGround = "height_above_ground";  // [m]
}  // namespace layers

// Value semantics: copying copies every layer. Every layer has the grid's size.
class LayeredRaster {
 public:
  LayeredRaster() = default;
  explicit LayeredRaster(SiteGrid grid) : grid_(std::move(grid)) {}

  [[nodiscard]] const SiteGrid& grid() const { return grid_; }

  // Adds (or resets) a layer filled with `fill`; returns it.
  Layer& Add(std::string_view name, float fill = kMissing);
  // Adds `layer`; INVALID_ARGUMENT when its size differs from the grid's.
  absl::Status Add(std::string_view name, Layer layer);

  [[nodiscard]] bool Has(std::string_view name) const;
  // NOT_FOUND when absent.
  [[nodiscard]] absl::StatusOr<const Layer*> Get(std::string_view name) const;
  [[nodiscard]] absl::StatusOr<Layer*> GetMutable(std::string_view name);
  // Precondition: Has(name). For code that just added the layer.
  [[nodiscard]] const Layer& at(std::string_view name) const;
  [[nodiscard]] Layer& at(std::string_view name);

  // True if a layer was removed.
  bool Remove(std::string_view name);
  [[nodiscard]] std::vector<std::string> LayerNames() const;

 private:
  SiteGrid grid_;
  std::map<std::string, Layer, std::less<>> layers_;
};

}  // namespace digmap
