// Hole filling: enclosed holes by the plane of their ground ring, open gaps from the nearest
// ground within reach.
#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/grid/plane_fit.h"
#include "core/ground/ground.h"
#include "core/ground/ring.h"
#include "core/ground/union_find.h"

namespace digmap::ground {
namespace {

bool SameSize(const Layer& a, const Layer& b) {
  return a.rows() == b.rows() && a.cols() == b.cols();
}


}  // namespace

absl::StatusOr<HoleFillStats> FillGroundHoles(Layer& ground, double cell_size,
                                              const GroundParams& params, GroundWorkspace& ws,
                                              std::span<const Layer* const> measured,
                                              const CancelToken& cancel,
                                              std::vector<std::uint8_t>* source) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (!(cell_size > 0.0)) return absl::InvalidArgumentError("cell_size must be > 0");
  HoleFillStats stats;
  const int rows = ground.rows(), cols = ground.cols();
  const std::int64_t n = ground.size();
  if (n > std::numeric_limits<std::int32_t>::max())
    return absl::InvalidArgumentError("grid too large for int32 cell indices");
  for (const Layer* m : measured) {
    if (m == nullptr || !SameSize(*m, ground))
      return absl::InvalidArgumentError("hole filling: measured layers differ in size");
  }
  if (source != nullptr && source->size() != static_cast<std::size_t>(ground.size()))
    return absl::InvalidArgumentError("hole filling: source has another size");
  auto mark = [&](std::int64_t i, GroundSource s) {
    if (source != nullptr) (*source)[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(s);
  };
  float* g = ground.data();
  ws.parent.resize(static_cast<std::size_t>(n));
  ws.mask.resize(static_cast<std::size_t>(n));
  std::int32_t* p = ws.parent.data();
  std::uint8_t* mask = ws.mask.data();
  constexpr std::uint8_t kGap = 1, kRing = 2, kQueued = 4, kUnmeasured = 8, kFilled = 16;
  constexpr std::uint8_t kUnknown = kGap | kUnmeasured;
  std::int64_t valid = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    std::uint8_t m = 0;
    if (!std::isnan(g[i])) {
      ++valid;
    } else if (!measured.empty()) {
      bool any = false;
      for (const Layer* l : measured) any = any || !std::isnan(l->data()[i]);
      if (!any) m = kUnmeasured;
    }
    mask[i] = m;
  }
  if (valid == 0)
    return absl::FailedPreconditionError("ground has no valid cell to fill holes from");
  // 8-connected components of the NaN cells.
  for (int r = 0; r < rows; ++r) {
    if (r % 64 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    const std::int64_t base = static_cast<std::int64_t>(r) * cols;
    for (int c = 0; c < cols; ++c) {
      const std::int32_t i = static_cast<std::int32_t>(base + c);
      if (!std::isnan(g[i]) || mask[i] == kUnmeasured) continue;
      mask[i] = kGap;
      p[i] = -1;
      if (c > 0 && (mask[i - 1] & kGap)) internal::Union(p, i, i - 1);
      if (r > 0) {
        const std::int32_t j = i - cols;
        if (c > 0 && (mask[j - 1] & kGap)) internal::Union(p, i, j - 1);
        if (mask[j] & kGap) internal::Union(p, i, j);
        if (c + 1 < cols && (mask[j + 1] & kGap)) internal::Union(p, i, j + 1);
      }
    }
  }
  // Dense hole ids: a root's entry becomes -(id + 1); members point at their root.
  std::vector<std::int32_t> hole_size;
  std::vector<std::uint8_t> touches_border;
  for (int r = 0; r < rows; ++r) {
    const std::int64_t base = static_cast<std::int64_t>(r) * cols;
    for (int c = 0; c < cols; ++c) {
      const std::int64_t i = base + c;
      if (!(mask[i] & kGap)) continue;
      std::int32_t id;
      if (p[i] < 0) {
        id = static_cast<std::int32_t>(hole_size.size());
        hole_size.push_back(0);
        touches_border.push_back(0);
        p[i] = -(id + 1);
      } else {
        const std::int32_t q = p[i];
        if (p[q] >= 0) p[i] = p[q];
        id = -p[p[i]] - 1;
      }
      ++hole_size[id];
      if (r == 0 || c == 0 || r == rows - 1 || c == cols - 1) touches_border[id] = 1;
    }
  }
  auto hole_of = [&](std::int64_t i) { return p[i] < 0 ? -p[i] - 1 : -p[p[i]] - 1; };
  const std::size_t num_holes = hole_size.size();
  ws.offsets.assign(num_holes + 1, 0);
  for (std::size_t h = 0; h < num_holes; ++h) ws.offsets[h + 1] = ws.offsets[h] + hole_size[h];
  ws.list.resize(static_cast<std::size_t>(ws.offsets[num_holes]));
  {
    std::vector<std::int32_t> fill(ws.offsets.begin(), ws.offsets.end() - 1);
    for (std::int64_t i = 0; i < n; ++i) {
      if (mask[i] & kGap) ws.list[fill[hole_of(i)]++] = static_cast<std::int32_t>(i);
    }
  }
  // Enclosed holes: ring plane.
  const int w = params.ring_width;
  std::vector<std::int32_t> ring;
  for (std::size_t h = 0; h < num_holes; ++h) {
    if (touches_border[h]) continue;
    if (params.max_hole_cells > 0 && hole_size[h] > params.max_hole_cells) continue;
    if (h % 256 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    const std::int32_t* cells = ws.list.data() + ws.offsets[h];
    const std::int32_t count = hole_size[h];
    const int r0 = cells[0] / cols, c0 = cells[0] % cols;
    PlaneFitSums sums;
    internal::GatherRing(
        std::span<const std::int32_t>(cells, static_cast<std::size_t>(count)), rows, cols, w, g,
        [&](std::int32_t j) {
          return !(mask[j] & (kGap | kRing | kUnmeasured | kFilled)) && !std::isnan(g[j]);
        },
        [&](std::int32_t j) { mask[j] |= kRing; }, ring, sums);
    for (std::int32_t j : ring) mask[j] &= static_cast<std::uint8_t>(~kRing);
    // No ground around it (a hole walled in by unmeasured cells): nothing to fill from here,
    // the open-gap fill decides (within reach of ground, or NaN).
    if (sums.n == 0) {
      for (std::int32_t k = 0; k < count; ++k) mask[cells[k]] |= kUnmeasured;
      continue;
    }
    // Collinear or too few ring cells: the ring's mean height (a flat plane).
    double a = 0, b = 0, c = sums.sz / sums.n;
    (void)sums.Solve(&a, &b, &c);
    for (std::int32_t k = 0; k < count; ++k) {
      const int r = cells[k] / cols, cc = cells[k] % cols;
      g[cells[k]] = static_cast<float>(a * (cc - c0) + b * (r0 - r) + c);
      mask[cells[k]] = kFilled;  // not a ring cell for later holes
      mark(cells[k], GroundSource::kPlane);
    }
    ++stats.holes;
    stats.hole_cells += count;
  }
  // Open gaps: breadth-first layers from the known cells inwards (unmeasured cells too).
  if (params.open_gap_fill == OpenGapFill::kNearest) {
    std::vector<std::int32_t>& frontier = ws.list;  // hole lists are no longer needed
    frontier.clear();
    auto has_known_neighbour = [&](std::int64_t i) {
      const int r = static_cast<int>(i / cols), c = static_cast<int>(i % cols);
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          const int rr = r + dr, cc = c + dc;
          if ((dr | dc) == 0 || rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
          if (!(mask[static_cast<std::int64_t>(rr) * cols + cc] & kUnknown)) return true;
        }
      }
      return false;
    };
    for (std::int64_t i = 0; i < n; ++i) {
      if ((mask[i] & kUnknown) && has_known_neighbour(i)) {
        mask[i] |= kQueued;
        frontier.push_back(static_cast<std::int32_t>(i));
      }
    }
    std::vector<std::int32_t> next;
    // Layer k of the breadth-first fill is k cells (8-neighbour steps) from ground.
    const auto max_layers =
        static_cast<std::int64_t>(std::floor(params.max_gap_fill_m / cell_size + 1e-9));
    std::int64_t layer = 0;
    while (!frontier.empty() && ++layer <= max_layers) {
      DIGMAP_RETURN_IF_ERROR(cancel.Check());
      ws.values.resize(frontier.size());
      for (std::size_t k = 0; k < frontier.size(); ++k) {
        const std::int32_t i = frontier[k];
        const int r = i / cols, c = i % cols;
        double sum = 0;
        int cnt = 0;
        for (int dr = -1; dr <= 1; ++dr) {
          for (int dc = -1; dc <= 1; ++dc) {
            const int rr = r + dr, cc = c + dc;
            if ((dr | dc) == 0 || rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
            const std::int64_t j = static_cast<std::int64_t>(rr) * cols + cc;
            if (!(mask[j] & kUnknown)) {
              sum += g[j];
              ++cnt;
            }
          }
        }
        ws.values[k] = cnt ? static_cast<float>(sum / cnt) : kMissing;
      }
      next.clear();
      for (std::size_t k = 0; k < frontier.size(); ++k) {
        g[frontier[k]] = ws.values[k];
        mask[frontier[k]] = 0;
        mark(frontier[k], GroundSource::kNearest);
      }
      stats.open_gap_cells += static_cast<std::int64_t>(frontier.size());
      for (std::int32_t i : frontier) {
        const int r = i / cols, c = i % cols;
        for (int dr = -1; dr <= 1; ++dr) {
          for (int dc = -1; dc <= 1; ++dc) {
            const int rr = r + dr, cc = c + dc;
            if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
            const std::int64_t j = static_cast<std::int64_t>(rr) * cols + cc;
            if ((mask[j] & kUnknown) && !(mask[j] & kQueued)) {
              mask[j] |= kQueued;
              next.push_back(static_cast<std::int32_t>(j));
            }
          }
        }
      }
      frontier.swap(next);
    }
  }
  stats.unfilled_cells = (n - valid) - stats.hole_cells - stats.open_gap_cells;
  for (std::int64_t i = 0; i < n && source != nullptr; ++i) {
    if (IsMissing(g[i])) mark(i, GroundSource::kNone);
  }
  return stats;
}

}  // namespace digmap::ground
