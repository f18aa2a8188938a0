// Validation and world -> cell conversion of the site grid.
#include "core/grid/site_grid.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace digmap {

absl::Status SiteGrid::Validate() const {
  if (crs.empty()) return absl::InvalidArgumentError("site grid: crs is empty");
  if (!std::isfinite(origin_x) || !std::isfinite(origin_y)) {
    return absl::InvalidArgumentError("site grid: origin is not finite");
  }
  if (!std::isfinite(cell_size) || cell_size <= 0.0 || cell_size > 1000.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("site grid: cell_size must be in (0, 1000] m, got ", cell_size));
  }
  if (rows < 1 || rows > kMaxCellsPerSide || cols < 1 || cols > kMaxCellsPerSide) {
    return absl::InvalidArgumentError(absl::StrCat("site grid: size ", rows, " x ", cols,
                                                   " cells is outside [1, ",
                                                   kMaxCellsPerSide, "] per side"));
  }
  return absl::OkStatus();
}

CellIndex SiteGrid::CellAtUnchecked(WorldPoint p) const {
  // Differences first, in float64: origin-relative metres keep sub-millimetre precision.
  const double local_x = p.x - origin_x;
  const double local_y = (origin_y + rows * cell_size) - p.y;  // metres south of north edge
  return {static_cast<int>(std::floor(local_y / cell_size)),
          static_cast<int>(std::floor(local_x / cell_size))};
}

std::optional<CellIndex> SiteGrid::CellAt(WorldPoint p) const {
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) return std::nullopt;
  const double local_x = (p.x - origin_x) / cell_size;
  const double local_y = ((origin_y + rows * cell_size) - p.y) / cell_size;
  // Range check in double before the int conversion (no overflow for far-away points).
  if (local_x < 0.0 || local_x >= cols || local_y < 0.0 || local_y >= rows) return std::nullopt;
  CellIndex c = CellAtUnchecked(p);
  if (!Contains(c)) return std::nullopt;  // rounding at the far edges
  return c;
}

}  // namespace digmap
