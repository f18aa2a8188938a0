// Piles read as ground: slope regions that rise above the ground ring around them.
//
// A pile's flanks (25-40 deg, less where it is flattened) are often below the paper's 30 deg,
// so region growing takes the pile for ground, and a pile that stands from the site's first
// flight is never caught by comparing days. What separates it from terrain is its shape:
// a region of sloping or non-ground cells that, with the flat ground it encloses, rises above
// the flat ground around it and encloses little flat ground (an apex, a truncated top). A pit
// lies below its ring; a fill embankment encloses a large flat top; natural terrain is
// flatter than bump_slope_deg.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/common/status_macros.h"
#include "core/grid/plane_fit.h"
#include "core/ground/ring.h"
#include "core/ground/ground.h"
#include "core/ground/slope_mask.h"
#include "core/ground/union_find.h"

namespace digmap::ground {
namespace {

constexpr std::int64_t kCancelStride = 1 << 16;

}  // namespace

absl::StatusOr<std::int64_t> RemoveGroundBumps(const Layer& surface, double cell_size,
                                               const GroundParams& params, GroundWorkspace& ws,
                                               Layer& day_ground, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (!(cell_size > 0.0)) return absl::InvalidArgumentError("cell_size must be > 0");
  const int rows = surface.rows(), cols = surface.cols();
  if (day_ground.rows() != rows || day_ground.cols() != cols) {
    return absl::InvalidArgumentError("bumps: day ground and surface differ in size");
  }
  const std::int64_t n = surface.size();
  if (n > std::numeric_limits<std::int32_t>::max())
    return absl::InvalidArgumentError("grid too large for int32 cell indices");
  // gentle[i]: the cell is flat ground (ground and flatter than bump_slope_deg).
  ws.mask2.resize(static_cast<std::size_t>(n));
  std::uint8_t* gentle = ws.mask2.data();
  DIGMAP_RETURN_IF_ERROR(internal::ComputeSlopeMask(surface, cell_size, params.bump_slope_deg,
                                                    params.min_fit_cells, gentle, cancel));
  float* d = day_ground.data();
  for (std::int64_t i = 0; i < n; ++i) gentle[i] = gentle[i] && !IsMissing(d[i]);

  // Components: 8-connected for the other cells (N), 4-connected for flat ground (F), so the
  // two never cross each other.
  ws.parent.resize(static_cast<std::size_t>(n));
  std::int32_t* p = ws.parent.data();
  for (int r = 0; r < rows; ++r) {
    if (r % 64 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    const std::int64_t base = static_cast<std::int64_t>(r) * cols;
    for (int c = 0; c < cols; ++c) {
      const std::int32_t i = static_cast<std::int32_t>(base + c);
      p[i] = -1;
      const bool f = gentle[i];
      if (c > 0 && gentle[i - 1] == f) internal::Union(p, i, i - 1);
      if (r > 0) {
        const std::int32_t j = i - cols;
        if (gentle[j] == f) internal::Union(p, i, j);
        if (!f) {
          if (c > 0 && !gentle[j - 1]) internal::Union(p, i, j - 1);
          if (c + 1 < cols && !gentle[j + 1]) internal::Union(p, i, j + 1);
        }
      }
    }
  }
  internal::CompressAll(p, n, [](std::int64_t) { return true; });
  auto root = [&](std::int64_t i) { return p[i] < 0 ? static_cast<std::int32_t>(i) : p[i]; };

  // Dense ids of the components.
  ws.labels.resize(static_cast<std::size_t>(n));
  std::int32_t* id = ws.labels.data();
  struct Comp {
    std::int64_t size = 0;
    std::int64_t ground = 0;  // N: steep ground cells in it
    bool flat = false;
    bool border = false;
    std::int32_t hole_of = -1;  // F: the one N component around it (-2: several or none)
    std::int64_t top = 0;       // N: flat cells of the holes it encloses
    int r0 = std::numeric_limits<int>::max(), r1 = -1, c0 = std::numeric_limits<int>::max(),
        c1 = -1;
  };
  std::vector<Comp> comps;
  std::int32_t largest_flat = -1;
  for (int r = 0; r < rows; ++r) {
    const std::int64_t base = static_cast<std::int64_t>(r) * cols;
    const bool edge_row = r == 0 || r == rows - 1;
    for (int c = 0; c < cols; ++c) {
      const std::int64_t i = base + c;
      const std::int32_t rt = root(i);
      if (rt == i) {
        id[i] = static_cast<std::int32_t>(comps.size());
        comps.push_back({});
        comps.back().flat = gentle[i] != 0;
      } else {
        id[i] = id[rt];
      }
      Comp& k = comps[id[i]];
      ++k.size;
      if (!gentle[i] && !IsMissing(d[i])) ++k.ground;
      if (edge_row || c == 0 || c == cols - 1) k.border = true;
      k.r0 = std::min(k.r0, r);
      k.r1 = std::max(k.r1, r);
      k.c0 = std::min(k.c0, c);
      k.c1 = std::max(k.c1, c);
    }
  }
  for (std::size_t k = 0; k < comps.size(); ++k) {
    if (comps[k].flat && (largest_flat < 0 || comps[k].size > comps[largest_flat].size)) {
      largest_flat = static_cast<std::int32_t>(k);
    }
  }
  // The N component around each flat component (4-neighbours).
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const std::int64_t i = static_cast<std::int64_t>(r) * cols + c;
      if (!gentle[i]) continue;
      Comp& f = comps[id[i]];
      if (f.hole_of == -2) continue;
      const std::int64_t nb[4] = {c > 0 ? i - 1 : -1, c + 1 < cols ? i + 1 : -1,
                                  r > 0 ? i - cols : -1, r + 1 < rows ? i + cols : -1};
      for (std::int64_t j : nb) {
        if (j < 0 || gentle[j]) continue;
        if (f.hole_of == -1) {
          f.hole_of = id[j];
        } else if (f.hole_of != id[j]) {
          f.hole_of = -2;
          break;
        }
      }
    }
  }
  for (std::size_t k = 0; k < comps.size(); ++k) {
    Comp& f = comps[k];
    if (!f.flat || f.border || f.hole_of < 0 || static_cast<std::int32_t>(k) == largest_flat) {
      if (f.flat) f.hole_of = -2;
      continue;
    }
    comps[f.hole_of].top += f.size;
  }
  // Candidate regions: N components with steep ground, inside the site, not too large.
  const double cell_area = cell_size * cell_size;
  const double max_cells = params.bump_max_area_m2 / cell_area;
  const double max_extent = params.bump_max_extent_m / cell_size;
  std::vector<std::int32_t> cand_index(comps.size(), -1);
  std::vector<std::int32_t> cands;
  for (std::size_t k = 0; k < comps.size(); ++k) {
    const Comp& c = comps[k];
    if (c.flat || c.border || c.ground == 0 || static_cast<double>(c.size + c.top) > max_cells ||
        std::max(c.r1 - c.r0, c.c1 - c.c0) + 1 > max_extent) {
      continue;
    }
    if (static_cast<double>(c.top) >= params.bump_max_top_share * (c.size + c.top)) continue;
    cand_index[k] = static_cast<std::int32_t>(cands.size());
    cands.push_back(static_cast<std::int32_t>(k));
  }
  if (cands.empty()) return 0;
  // Cell lists of the candidates (N cells only; their holes are found through hole_of).
  std::vector<std::int64_t> offsets(cands.size() + 1, 0);
  for (std::int64_t i = 0; i < n; ++i) {
    const std::int32_t ci = cand_index[id[i]];
    if (ci >= 0) ++offsets[ci + 1];
  }
  for (std::size_t k = 0; k < cands.size(); ++k) offsets[k + 1] += offsets[k];
  std::vector<std::int32_t> cells(static_cast<std::size_t>(offsets.back()));
  {
    std::vector<std::int64_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::int64_t i = 0; i < n; ++i) {
      const std::int32_t ci = cand_index[id[i]];
      if (ci >= 0) cells[fill[ci]++] = static_cast<std::int32_t>(i);
    }
  }
  // Per candidate: plane through the flat ground ring outside it (not its holes), then the
  // rise of its ground cells above that plane.
  const int w = params.bump_ring_cells;
  std::vector<char> is_pile(cands.size(), 0);
  std::vector<std::int64_t> seen_stamp(static_cast<std::size_t>(0));
  std::vector<std::int32_t> ring;
  std::vector<float> flank;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    if (k % 256 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    const std::int32_t comp = cands[k];
    const std::int32_t* cs = cells.data() + offsets[k];
    const std::int64_t count = offsets[k + 1] - offsets[k];
    const int r0 = cs[0] / cols, c0 = cs[0] % cols;
    PlaneFitSums sums;
    internal::GatherRing(
        std::span<const std::int32_t>(cs, static_cast<std::size_t>(count)), rows, cols, w, d,
        [&](std::int32_t j) { return gentle[j] == 1 && comps[id[j]].hole_of != comp; },
        [&](std::int32_t j) { gentle[j] = 2; }, ring, sums);
    for (std::int32_t j : ring) gentle[j] = 1;
    if (sums.n < 3) continue;
    double a = 0, b = 0, c = sums.sz / sums.n;
    (void)sums.Solve(&a, &b, &c);
    double max_rise = -1e30, sum_rise = 0;
    std::int64_t m = 0;
    flank.clear();
    for (std::int64_t q = 0; q < count; ++q) {
      const std::int32_t i = cs[q];
      if (IsMissing(d[i])) continue;
      const int r = i / cols, cc = i % cols;
      const double e = surface.data()[i] - (a * (cc - c0) + b * (r0 - r) + c);
      max_rise = std::max(max_rise, e);
      sum_rise += e;
      ++m;
      const double incl =
          internal::CellInclinationDeg(surface, cell_size, r, cc, params.min_fit_cells);
      if (!std::isnan(incl)) flank.push_back(static_cast<float>(incl));
    }
    if (m == 0 || !(max_rise > params.bump_min_rise_m) || !(sum_rise > 0.0) || flank.empty()) {
      continue;
    }
    std::nth_element(flank.begin(), flank.begin() + static_cast<std::ptrdiff_t>(flank.size() / 2),
                     flank.end());
    if (flank[flank.size() / 2] >= params.bump_min_flank_deg) is_pile[k] = 1;
  }
  // Remove the piles' ground cells and the flat tops they enclose.
  std::int64_t removed = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    if (IsMissing(d[i])) continue;
    std::int32_t comp = id[i];
    if (gentle[i]) comp = comps[comp].hole_of;
    if (comp < 0) continue;
    const std::int32_t ci = cand_index[comp];
    if (ci >= 0 && is_pile[ci]) {
      d[i] = kMissing;
      ++removed;
    }
  }
  return removed;
}

}  // namespace digmap::ground
