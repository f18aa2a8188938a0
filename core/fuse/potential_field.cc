// Potential fields of eqs. (2)-(3).
#include "core/fuse/potential_field.h"

#include <algorithm>
#include <climits>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace digmap::fuse {

absl::Status PotentialParams::Validate() const {
  if (!(full_radius_m >= 0.0) || !(zero_radius_m > full_radius_m) || !(zero_radius_m <= 100.0))
    return absl::InvalidArgumentError(
        absl::StrCat("PotentialParams: need 0 <= full_radius_m < zero_radius_m <= 100, got ",
                     full_radius_m, " and ", zero_radius_m));
  return absl::OkStatus();
}

double ObjectPotential(double d, const PotentialParams& params) {
  if (d <= params.full_radius_m) return 1.0;
  if (d <= params.zero_radius_m)
    return (params.zero_radius_m - d) / (params.zero_radius_m - params.full_radius_m);
  return 0.0;
}

bool ObjectStamper::Prepare(const SiteGrid& grid, const std::vector<CellIndex>& cells,
                            const PotentialParams& params) {
  int rmin = INT_MAX, rmax = INT_MIN, cmin = INT_MAX, cmax = INT_MIN;
  for (const CellIndex& c : cells) {
    if (!grid.Contains(c)) continue;
    rmin = std::min(rmin, c.row);
    rmax = std::max(rmax, c.row);
    cmin = std::min(cmin, c.col);
    cmax = std::max(cmax, c.col);
  }
  if (rmin == INT_MAX) return false;
  const int reach = static_cast<int>(std::ceil(params.zero_radius_m / grid.cell_size)) + 1;
  r0_ = std::max(0, rmin - reach);
  c0_ = std::max(0, cmin - reach);
  const int r1 = std::min(grid.rows - 1, rmax + reach);
  const int c1 = std::min(grid.cols - 1, cmax + reach);
  h_ = r1 - r0_ + 1;
  w_ = c1 - c0_ + 1;
  mask_.assign(static_cast<std::size_t>(h_) * w_, 0);
  for (const CellIndex& c : cells) {
    if (!grid.Contains(c)) continue;
    mask_[static_cast<std::size_t>(c.row - r0_) * w_ + (c.col - c0_)] = 1;
  }
  edt_.SquaredEdt(mask_.data(), h_, w_, dist2_);
  return true;
}

absl::StatusOr<Layer> DayClassField(const SiteGrid& grid, const std::vector<Detection>& detections,
                                    ObjectClass object_class, const PotentialParams& params) {
  DIGMAP_RETURN_IF_ERROR(grid.Validate());
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  Layer out(grid.rows, grid.cols, 0.0f);
  ObjectStamper stamper;
  for (const Detection& d : detections) {
    if (d.object_class != object_class) continue;
    stamper.Stamp(grid, d.footprint.cells, params,
                  [&](int r, int c, float f) { out.at(r, c) += f; });
  }
  for (float& v : out.values()) v = std::min(v, 1.0f);
  return out;
}

}  // namespace digmap::fuse
