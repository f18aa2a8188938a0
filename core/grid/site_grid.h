// The site grid: a projected CRS, a float64 world origin and square cells.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"

namespace digmap {

// A world coordinate in the site CRS [m]. Always float64: real sites sit at x ~ 4e5,
// y ~ 4e6, where float32 steps are 3-6 cm.
struct WorldPoint {
  double x = 0.0;
  double y = 0.0;
  friend bool operator==(const WorldPoint&, const WorldPoint&) = default;
};

// A cell of the grid. Row 0 is the northern-most row (raster / GeoTIFF order), column 0
// the western-most column. Values outside [0, rows) x [0, cols) are valid "outside" keys.
struct CellIndex {
  int row = 0;
  int col = 0;
  friend bool operator==(const CellIndex&, const CellIndex&) = default;
};

// Grid geometry of a site. A value type; cheap to copy.
//
// Limits: 1 <= rows, cols <= kMaxCellsPerSide; cell_size in (0, 1000] m; origin finite.
struct SiteGrid {
  static constexpr int kMaxCellsPerSide = 1 << 17;  // 131072 cells; 32 km at 0.25 m

  std::string crs = "EPSG:6691";  // EPSG code ("EPSG:6691") or WKT
  double origin_x = 0.0;          // world x of the lower-left (south-west) corner [m]
  double origin_y = 0.0;          // world y of the lower-left (south-west) corner [m]
  double cell_size = 0.25;        // [m]
  int rows = 0;                   // north-south extent [cells]
  int cols = 0;                   // east-west extent [cells]

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;

  [[nodiscard]] std::int64_t num_cells() const {
    return static_cast<std::int64_t>(rows) * static_cast<std::int64_t>(cols);
  }
  [[nodiscard]] double width_m() const { return cols * cell_size; }
  [[nodiscard]] double height_m() const { return rows * cell_size; }

  // World coordinate of the centre of `cell` (which need not be inside the grid).
  [[nodiscard]] WorldPoint CellCenter(CellIndex cell) const {
    return {origin_x + (cell.col + 0.5) * cell_size,
            origin_y + (rows - cell.row - 0.5) * cell_size};
  }

  // The cell containing `p`, without a bounds check (may be outside the grid). A point on
  // a cell edge belongs to the cell east of it (column) and south of it (row).
  [[nodiscard]] CellIndex CellAtUnchecked(WorldPoint p) const;

  // The cell containing `p`, or nullopt when `p` is outside the grid or not finite.
  [[nodiscard]] std::optional<CellIndex> CellAt(WorldPoint p) const;

  [[nodiscard]] bool Contains(CellIndex c) const {
    return c.row >= 0 && c.row < rows && c.col >= 0 && c.col < cols;
  }
  [[nodiscard]] bool Contains(WorldPoint p) const { return CellAt(p).has_value(); }

  // Row-major linear index; `c` must be inside.
  [[nodiscard]] std::int64_t LinearIndex(CellIndex c) const {
    return static_cast<std::int64_t>(c.row) * cols + c.col;
  }
  [[nodiscard]] CellIndex FromLinear(std::int64_t i) const {
    return {static_cast<int>(i / cols), static_cast<int>(i % cols)};
  }

  // GDAL geotransform (north-up): {x_nw, cell, 0, y_nw, 0, -cell}.
  [[nodiscard]] std::array<double, 6> GeoTransform() const {
    return {origin_x, cell_size, 0.0, origin_y + rows * cell_size, 0.0, -cell_size};
  }

  // Same geometry (CRS string, origin, cell size and size compared exactly).
  friend bool operator==(const SiteGrid&, const SiteGrid&) = default;
};

}  // namespace digmap
