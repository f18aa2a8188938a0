// The ground ring around a set of cells, shared by the ground steps (internal to core/ground).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/grid/plane_fit.h"

namespace digmap::ground::internal {

// Visits the cells within w (Chebyshev distance) of any of `cells` (row-major indices on a
// rows x cols grid) for which take(j) is true, each once: claim(j) marks it taken (take must
// then return false for it), it is appended to `ring` and (col - c0, r0 - row, z[j]) is added
// to `sums`, with (r0, c0) the first cell's row and column (well-conditioned sums). The
// caller clears its marks over `ring` afterwards.
template <class Take, class Claim>
void GatherRing(std::span<const std::int32_t> cells, int rows, int cols, int w, const float* z,
                Take&& take, Claim&& claim, std::vector<std::int32_t>& ring, PlaneFitSums& sums) {
  ring.clear();
  if (cells.empty()) return;
  const int r0 = cells[0] / cols, c0 = cells[0] % cols;
  for (const std::int32_t i : cells) {
    const int r = i / cols, c = i % cols;
    for (int dr = -w; dr <= w; ++dr) {
      const int rr = r + dr;
      if (rr < 0 || rr >= rows) continue;
      for (int dc = -w; dc <= w; ++dc) {
        const int cc = c + dc;
        if (cc < 0 || cc >= cols) continue;
        const std::int32_t j = rr * cols + cc;
        if (!take(j)) continue;
        claim(j);
        ring.push_back(j);
        sums.Add(cc - c0, r0 - rr, z[j]);
      }
    }
  }
}

}  // namespace digmap::ground::internal
