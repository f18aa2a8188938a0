// The small site every fuzz target reads onto, and bounds that keep one input cheap.
#pragma once

#include "core/grid/site_grid.h"

namespace digmap::fuzz {

inline SiteGrid Site(int cells) {
  SiteGrid site;
  site.crs = "EPSG:6677";
  site.origin_x = 381000.0;
  site.origin_y = 3951000.0;
  site.cell_size = 0.25;
  site.rows = cells;
  site.cols = cells;
  return site;
}

inline constexpr long kMaxSourceCells = 1 << 22;
inline constexpr long kMaxBlockBytes = 16 << 20;
inline constexpr long kMaxPoints = 1 << 20;

}  // namespace digmap::fuzz
