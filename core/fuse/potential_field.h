// Potential fields of eqs. (2)-(3): per object and per day and class.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/object_class.h"
#include "core/fuse/edt.h"
#include "core/grid/layer.h"
#include "core/grid/site_grid.h"
#include "core/objects/detection.h"

namespace digmap::fuse {

// Shape of the per-object field, eq. (2).
struct PotentialParams {
  double full_radius_m = 2.5;  // F = 1 for d <= full_radius_m [m]
  double zero_radius_m = 5.0;  // F = (zero - d) / (zero - full) up to here, 0 beyond [m]

  // INVALID_ARGUMENT unless 0 <= full_radius_m < zero_radius_m <= 100.
  [[nodiscard]] absl::Status Validate() const;
};

// Eq. (2): the field at distance `d` [m] from an object's footprint.
[[nodiscard]] double ObjectPotential(double d, const PotentialParams& params);

// Visits the cells where one object's field is positive. d is the exact Euclidean
// distance [m] from a cell centre to the nearest footprint cell centre (computed by an exact
// EDT over a window around the footprint: the field is 0 beyond zero_radius_m, so the
// window is exact). Footprint cells outside the grid are ignored. Reuses `ws` buffers.
class ObjectStamper {
 public:
  // fn(int row, int col, float potential) for every cell with potential > 0.
  template <typename Fn>
  void Stamp(const SiteGrid& grid, const std::vector<CellIndex>& cells,
             const PotentialParams& params, Fn&& fn);

 private:
  // Fills window_ (bounding box of the footprint grown by the zero radius, clipped to the
  // grid) and dist2_; false when no footprint cell is inside the grid.
  bool Prepare(const SiteGrid& grid, const std::vector<CellIndex>& cells,
               const PotentialParams& params);
  int r0_ = 0, c0_ = 0, h_ = 0, w_ = 0;
  std::vector<std::uint8_t> mask_;
  std::vector<float> dist2_;
  EdtWorkspace edt_;
};

// Eq. (3): the field of one day and class on the whole grid (sum over that class's
// detections, capped at 1). Dense; for tests, tools and small sites. INVALID_ARGUMENT for
// bad params or grid.
[[nodiscard]] absl::StatusOr<Layer> DayClassField(const SiteGrid& grid,
                                                  const std::vector<Detection>& detections,
                                                  ObjectClass object_class,
                                                  const PotentialParams& params = {});

// --- implementation --------------------------------------------------------------------

template <typename Fn>
void ObjectStamper::Stamp(const SiteGrid& grid, const std::vector<CellIndex>& cells,
                          const PotentialParams& params, Fn&& fn) {
  if (!Prepare(grid, cells, params)) return;
  const double cs = grid.cell_size;
  const double full2 = (params.full_radius_m / cs) * (params.full_radius_m / cs);
  const double zero2 = (params.zero_radius_m / cs) * (params.zero_radius_m / cs);
  const double span = params.zero_radius_m - params.full_radius_m;
  for (int r = 0; r < h_; ++r) {
    const float* d2 = dist2_.data() + static_cast<std::size_t>(r) * w_;
    for (int c = 0; c < w_; ++c) {
      const double q = d2[c];
      if (q >= zero2) continue;
      float f;
      if (q <= full2) {
        f = 1.0f;
      } else {
        const double d = std::sqrt(q) * cs;
        f = static_cast<float>((params.zero_radius_m - d) / span);
        if (!(f > 0.0f)) continue;
      }
      fn(r0_ + r, c0_ + c, f);
    }
  }
}

}  // namespace digmap::fuse
