// An operator's surface labels of one orthophoto as a class layer: polygons of a class, a
// class raster, or both (the raster's cells win).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/surface_class.h"
#include "core/grid/geometry.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"

namespace digmap::sitemap {

// A polygon (world coordinates, >= 3 vertices) whose cells show `surface_class`.
struct SurfaceRegion {
  SurfaceClass surface_class = SurfaceClass::kSoil;
  Polygon polygon;
};

struct SurfaceLabels {
  Layer labels;                           // SurfaceClass index per cell, NaN unlabelled
  std::vector<std::int64_t> per_class;    // labelled cells per class (kNumSurfaceClasses)
  std::int64_t total = 0;                 // labelled cells
};

// Cells whose centre lies in a region take its class (later regions win), then every raster
// cell (row-major, grid.num_cells() bytes; empty: none) other than surface::kUndefined sets its
// class. INVALID_ARGUMENT for a polygon of fewer than 3 vertices, a raster of another size
// or a byte that is no class (naming its cell), and labels that cover no cell of the site.
[[nodiscard]] absl::StatusOr<SurfaceLabels> RasterizeSurfaceLabels(
    const SiteGrid& grid, std::span<const SurfaceRegion> regions, std::string_view raster);

}  // namespace digmap::sitemap
