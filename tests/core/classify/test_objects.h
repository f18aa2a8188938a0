// Hand-computable synthetic objects on a flat site for the classify tests.
#pragma once

#include <vector>

#include "core/grid/raster.h"

namespace digmap::classify::testing {

// A flat site (ground 0) of rows x cols cells with 1-band "elevation".
inline LayeredRaster FlatSite(int rows, int cols, double cell = 0.25) {
  SiteGrid grid;
  grid.origin_x = 400000.0;
  grid.origin_y = 4000000.0;
  grid.cell_size = cell;
  grid.rows = rows;
  grid.cols = cols;
  LayeredRaster dem(grid);
  dem.Add(layers::kElevation, 0.0f);
  return dem;
}

// Raises rows [r0, r0 + nr) x cols [c0, c0 + nc) to `height`; returns the cells.
inline std::vector<CellIndex> AddBox(LayeredRaster& dem, int r0, int c0, int nr, int nc,
                                     float height) {
  std::vector<CellIndex> cells;
  Layer& e = dem.at(layers::kElevation);
  for (int r = r0; r < r0 + nr; ++r) {
    for (int c = c0; c < c0 + nc; ++c) {
      e.at(r, c) = height;
      cells.push_back({r, c});
    }
  }
  return cells;
}

}  // namespace digmap::classify::testing
