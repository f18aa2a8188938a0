// Surface label rasterization.
#include "core/sitemap/surface_labels.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/surface/colour_depth.h"

namespace digmap::sitemap {

absl::StatusOr<SurfaceLabels> RasterizeSurfaceLabels(const SiteGrid& grid,
                                                     std::span<const SurfaceRegion> regions,
                                                     std::string_view raster) {
  SurfaceLabels out;
  out.labels = Layer(grid.rows, grid.cols);
  for (std::size_t k = 0; k < regions.size(); ++k) {
    if (regions[k].polygon.size() < 3) {
      return absl::InvalidArgumentError(
          absl::StrCat("regions[", k, "].polygon: a polygon needs at least 3 vertices"));
    }
    const float value = static_cast<float>(ToIndex(regions[k].surface_class));
    ForEachCellInPolygon(grid, regions[k].polygon,
                         [&](std::int64_t i) { out.labels.data()[i] = value; });
  }
  if (!raster.empty()) {
    if (static_cast<std::int64_t>(raster.size()) != grid.num_cells()) {
      return absl::InvalidArgumentError(absl::StrCat("raster has ", raster.size(),
                                                     " bytes; the site grid has ", grid.rows,
                                                     " x ", grid.cols, " cells"));
    }
    for (std::int64_t i = 0; i < grid.num_cells(); ++i) {
      const auto v = static_cast<std::uint8_t>(raster[i]);
      if (v == surface::kUndefined) continue;
      if (v >= kNumSurfaceClasses) {
        const CellIndex c = grid.FromLinear(i);
        return absl::InvalidArgumentError(
            absl::StrCat("raster cell (", c.row, ", ", c.col, ") holds ", v,
                         ": neither a class index (< ", kNumSurfaceClasses, ") nor 255"));
      }
      out.labels.data()[i] = static_cast<float>(v);
    }
  }
  out.per_class.assign(kNumSurfaceClasses, 0);
  for (std::int64_t i = 0; i < out.labels.size(); ++i) {
    const float v = out.labels.data()[i];
    if (std::isnan(v)) continue;
    ++out.per_class[static_cast<int>(v)];
    ++out.total;
  }
  if (out.total == 0) return absl::InvalidArgumentError("the labels cover no cell of the site");
  return out;
}

}  // namespace digmap::sitemap
