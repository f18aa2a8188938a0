// The per-cell slope test shared by the ground steps (internal to core/ground).
#pragma once

#include <cstdint>

#include "absl/status/status.h"
#include "core/common/cancel.h"
#include "core/grid/layer.h"

namespace digmap::ground::internal {

// out[i] = 1 where the least-squares plane through the valid cells of the 3x3 window around
// cell i (at least min_fit_cells of them, centre valid) is inclined less than max_deg, else
// 0. Interior cells with a full window use the closed form of the symmetric fit.
[[nodiscard]] absl::Status ComputeSlopeMask(const Layer& surface, double cell_size, double max_deg,
                                            int min_fit_cells, std::uint8_t* out,
                                            const CancelToken& cancel);

// Inclination [deg] of the same plane fit at one cell; NaN where it cannot be fitted.
[[nodiscard]] double CellInclinationDeg(const Layer& surface, double cell_size, int row, int col,
                                        int min_fit_cells);

}  // namespace digmap::ground::internal
