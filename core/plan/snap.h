// Moving a point off an obstacle: the nearest free cell of a costmap.
#pragma once

#include "core/grid/site_grid.h"
#include "core/plan/costmap.h"

namespace digmap::plan {

// `p` when its cell is in the grid and not lethal; else the centre of the nearest non-lethal
// cell whose centre lies within `radius_m` of `p` (ties: the first in row-major order); `p`
// unchanged when there is none. Site entrances usually lie on the site edge, inside the
// inflated border, so a start defaulted to the entrance is snapped.
[[nodiscard]] WorldPoint SnapToFree(const Costmap& costmap, WorldPoint p, double radius_m);

}  // namespace digmap::plan
