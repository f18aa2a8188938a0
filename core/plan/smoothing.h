// Path smoothing by gradient descent on smoothness + obstacle terms, kept collision-free.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/grid/site_grid.h"
#include "core/plan/costmap.h"

namespace digmap::plan {

// The paper cites conjugate-gradient path smoothing (Mizuno et al. 2019). This is the
// plain gradient-descent form of the same objective: for interior waypoints x_i,
//   E = w_smooth sum |x_{i-1} - 2 x_i + x_{i+1}|^2 + w_data sum |x_i - x0_i|^2
//     + w_obstacle sum max(0, inflation + extra_clearance - clearance(x_i))^2,
// with a move rejected when it would bring a segment into a lethal cell (so the result is
// collision-free whenever the input is) or raise the semantic soft cost (cell cost - 1)
// integrated along its two segments (so smoothing does not cut into the frequently
// occupied areas the search avoided).
struct SmoothingParams {
  int iterations = 150;
  double waypoint_spacing_m = 1.0;  // initial waypoints at most this far apart along the path
  double w_smooth = 0.4;
  double w_data = 0.05;             // pull towards the A* waypoint (keeps the semantic choice)
  double w_obstacle = 0.3;
  double extra_clearance_m = 1.0;   // obstacle term acts below inflation radius + this [m]
  double step = 0.5;                // gradient step (dimensionless, <= 1)
  double collision_step_m = 0.05;   // sampling along segments for the collision check [m]

  [[nodiscard]] absl::Status Validate() const;
};

// True when every grid cell whose interior the segment a->b passes through (exact grid
// traversal; passing exactly through a cell corner, as an A* diagonal step does, does not
// enter the two side cells) is inside the grid and not lethal. `step_m` is unused.
[[nodiscard]] bool SegmentFree(const Costmap& costmap, WorldPoint a, WorldPoint b, double step_m);

// Smooths a cell path (start .. goal, 8-connected, non-lethal). Endpoints stay fixed.
// Returns world waypoints. CANCELLED / DEADLINE_EXCEEDED; INVALID_ARGUMENT for bad params.
[[nodiscard]] absl::StatusOr<std::vector<WorldPoint>> SmoothPath(
    const Costmap& costmap, const std::vector<CellIndex>& cells,
    const SmoothingParams& params = {}, const CancelToken& cancel = {});

// Length [m] of a polyline.
[[nodiscard]] double PolylineLength(const std::vector<WorldPoint>& pts);

}  // namespace digmap::plan
