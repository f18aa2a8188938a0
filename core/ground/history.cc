// The ground history of earlier flights: the most recent observation of every cell, moved by
// the change measured around it, and today's check of its own ground against it.
//
// The paper fuses the days' grounds by their mean after a 3-sigma check against the
// multi-day median. On a site where a pit deepens 20 cm a day, that median lags metres behind
// after a week, the check then drops today's correct ground, and the mean stays near an old
// level. Here the newest observation wins; a cell hidden today takes its last observation,
// moved by the median change of the ground observed around it on both flights; and only a
// rise of more than the object threshold is doubted (something placed on the ground), unless
// it covers a large area (fill placed in one lift).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/common/status_macros.h"
#include "core/ground/ground.h"
#include "core/ground/slope_mask.h"
#include "core/ground/ring.h"
#include "core/ground/union_find.h"

namespace digmap::ground {
namespace {

constexpr std::uint8_t kAgeNever = 255;
constexpr std::uint8_t kAgeMax = 254;
constexpr std::int64_t kCancelStride = 1 << 16;
constexpr int kTrendStride = 2;  // BlockTrend samples every kTrendStride-th row and column

struct BlockGrid {
  int block = 1;  // cells per block side
  int brows = 0, bcols = 0;
};

BlockGrid MakeBlocks(int rows, int cols, double cell_size, const GroundParams& params) {
  BlockGrid g;
  g.block = std::max(1, static_cast<int>(std::lround(params.trend_block_m / cell_size)));
  g.brows = (rows + g.block - 1) / g.block;
  g.bcols = (cols + g.block - 1) / g.block;
  return g;
}

// Per block: the median of today - estimate over the cells observed today and on the
// estimate's latest flight (age 0), ignoring differences beyond max_rise_m (objects read as
// ground on either side). Blocks with too few samples take the mean of their neighbours
// (a few rings), else 0; blocks beyond max_trend_m are not applied (0).
absl::Status BlockTrend(const Layer& today, const GroundHistory& h, const BlockGrid& bg,
                        const GroundParams& params, GroundWorkspace& ws,
                        const CancelToken& cancel) {
  const int rows = today.rows(), cols = today.cols();
  ws.trend.assign(static_cast<std::size_t>(bg.brows) * bg.bcols, kMissing);
  std::vector<float>& v = ws.samples;
  const float lim = static_cast<float>(params.max_rise_m);
  for (int br = 0; br < bg.brows; ++br) {
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    for (int bc = 0; bc < bg.bcols; ++bc) {
      v.clear();
      const int r1 = std::min(rows, (br + 1) * bg.block), c1 = std::min(cols, (bc + 1) * bg.block);
      // Every other row and column: a block's median from a quarter of its cells (256 of an
      // 8 m block's 1024 at 0.25 m) is as good a change estimate at a quarter of the cost;
      // the server folds up to 10 earlier flights per upload.
      for (int r = br * bg.block; r < r1; r += kTrendStride) {
        const float* t = today.row_ptr(r);
        const float* e = h.estimate.row_ptr(r);
        const std::uint8_t* a = h.age.data() + static_cast<std::size_t>(r) * cols;
        for (int c = bc * bg.block; c < c1; c += kTrendStride) {
          if (a[c] != 0 || IsMissing(t[c]) || IsMissing(e[c])) continue;
          const float diff = t[c] - e[c];
          if (std::fabs(diff) < lim) v.push_back(diff);
        }
      }
      if (static_cast<int>(v.size()) < params.trend_min_samples) continue;
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      ws.trend[static_cast<std::size_t>(br) * bg.bcols + bc] = v[v.size() / 2];
    }
  }
  // Empty blocks from their neighbours, a ring at a time (at most 3 rings), then 0.
  std::vector<float> next = ws.trend;
  for (int pass = 0; pass < 3; ++pass) {
    bool any = false;
    for (int br = 0; br < bg.brows; ++br) {
      for (int bc = 0; bc < bg.bcols; ++bc) {
        const std::size_t k = static_cast<std::size_t>(br) * bg.bcols + bc;
        if (!IsMissing(ws.trend[k])) continue;
        double sum = 0;
        int cnt = 0;
        for (int dr = -1; dr <= 1; ++dr) {
          for (int dc = -1; dc <= 1; ++dc) {
            const int rr = br + dr, cc = bc + dc;
            if (rr < 0 || cc < 0 || rr >= bg.brows || cc >= bg.bcols) continue;
            const float t = ws.trend[static_cast<std::size_t>(rr) * bg.bcols + cc];
            if (!IsMissing(t)) {
              sum += t;
              ++cnt;
            }
          }
        }
        if (cnt > 0) {
          next[k] = static_cast<float>(sum / cnt);
          any = true;
        }
      }
    }
    ws.trend = next;
    if (!any) break;
  }
  for (float& t : ws.trend) {
    if (IsMissing(t) || std::fabs(t) > params.max_trend_m) t = 0.0f;
  }
  return absl::OkStatus();
}

// The block trend along one row: bilinear between block centres, with the row
// interpolation done once per row and the column weights once per grid.
class RowTrend {
 public:
  RowTrend(const std::vector<float>& trend, const BlockGrid& bg, int cols)
      : trend_(trend), bg_(bg), c0_(cols), c1_(cols), fx_(cols), row_(bg.bcols) {
    for (int c = 0; c < cols; ++c) {
      const double x = (c + 0.5) / bg.block - 0.5;
      const int c0 = std::clamp(static_cast<int>(std::floor(x)), 0, bg.bcols - 1);
      c0_[c] = c0;
      c1_[c] = std::min(c0 + 1, bg.bcols - 1);
      fx_[c] = static_cast<float>(std::clamp(x - c0, 0.0, 1.0));
    }
    all_zero_ = std::all_of(trend.begin(), trend.end(), [](float t) { return t == 0.0f; });
  }
  [[nodiscard]] bool all_zero() const { return all_zero_; }
  void SetRow(int r) {
    const double y = (r + 0.5) / bg_.block - 0.5;
    const int r0 = std::clamp(static_cast<int>(std::floor(y)), 0, bg_.brows - 1);
    const int r1 = std::min(r0 + 1, bg_.brows - 1);
    const float fy = static_cast<float>(std::clamp(y - r0, 0.0, 1.0));
    const float* a = trend_.data() + static_cast<std::size_t>(r0) * bg_.bcols;
    const float* b = trend_.data() + static_cast<std::size_t>(r1) * bg_.bcols;
    for (int bc = 0; bc < bg_.bcols; ++bc) row_[bc] = a[bc] + (b[bc] - a[bc]) * fy;
  }
  [[nodiscard]] float At(int c) const {
    const float a = row_[c0_[c]];
    return a + (row_[c1_[c]] - a) * fx_[c];
  }

 private:
  const std::vector<float>& trend_;
  BlockGrid bg_;
  std::vector<int> c0_, c1_;
  std::vector<float> fx_, row_;
  bool all_zero_ = true;
};

// Moves the estimate of the cells `today` does not see by the block trend; today's cells
// replace the estimate when `replace`. Returns the number of moved cells.
std::int64_t Advance(const Layer& today, const BlockGrid& bg, const std::vector<float>& trend,
                     bool replace, GroundHistory& h) {
  const int rows = today.rows(), cols = today.cols();
  std::int64_t moved = 0;
  RowTrend rt(trend, bg, cols);
  for (int r = 0; r < rows; ++r) {
    const float* t = today.row_ptr(r);
    float* e = h.estimate.row_ptr(r);
    std::uint8_t* a = h.age.data() + static_cast<std::size_t>(r) * cols;
    if (!rt.all_zero()) rt.SetRow(r);
    for (int c = 0; c < cols; ++c) {
      if (!IsMissing(t[c])) {
        if (replace) {
          e[c] = t[c];
          a[c] = 0;
        }
        continue;
      }
      if (IsMissing(e[c])) continue;
      if (!rt.all_zero()) {
        const float dz = rt.At(c);
        if (dz != 0.0f) {
          e[c] += dz;
          ++moved;
        }
      }
      if (replace && a[c] < kAgeMax) ++a[c];
    }
  }
  return moved;
}

// A small risen area whose ground now stands more than max_rise_m above the plane through the
// unrisen ground ring around it is something placed on the ground, however gentle its slopes
// (a pile's flat or truncated top passes the flatness test and lowers the median slope):
// a backfilled pit ends level with its surroundings, and a regraded or filled area meets
// them over ramps, so its mean height above the ring stays below the object threshold.
// Sets placed[k] for such components k (roots sorted; p the union-find forest of `rise`).
absl::Status MarkProtrudingRises(const Layer& day_ground, const std::uint8_t* rise,
                                 std::int32_t* p, const std::vector<std::int32_t>& roots,
                                 double accept_cells, const GroundParams& params,
                                 GroundWorkspace& ws, std::vector<char>& placed,
                                 const CancelToken& cancel) {
  const int rows = day_ground.rows(), cols = day_ground.cols();
  const std::int64_t n = day_ground.size();
  const float* d = day_ground.data();
  const std::size_t m = roots.size();
  auto index_of = [&](std::int32_t i) {
    const std::int32_t root = internal::Find(p, i);
    return static_cast<std::size_t>(std::lower_bound(roots.begin(), roots.end(), root) -
                                    roots.begin());
  };
  // Component cell lists (CSR), only for the small components not already placed.
  std::vector<std::int64_t> offsets(m + 1, 0);
  std::vector<char> check(m, 0);
  for (std::size_t k = 0; k < m; ++k) check[k] = !placed[k] && -p[roots[k]] < accept_cells;
  ws.labels.assign(static_cast<std::size_t>(n), -1);
  std::int32_t* comp = ws.labels.data();
  for (std::int64_t i = 0; i < n; ++i) {
    if (!rise[i]) continue;
    const std::size_t k = index_of(static_cast<std::int32_t>(i));
    comp[i] = static_cast<std::int32_t>(k);
    if (check[k]) ++offsets[k + 1];
  }
  for (std::size_t k = 0; k < m; ++k) offsets[k + 1] += offsets[k];
  std::vector<std::int32_t> cells(static_cast<std::size_t>(offsets[m]));
  {
    std::vector<std::int64_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::int64_t i = 0; i < n; ++i) {
      if (rise[i] && check[static_cast<std::size_t>(comp[i])]) {
        cells[static_cast<std::size_t>(fill[static_cast<std::size_t>(comp[i])]++)] =
            static_cast<std::int32_t>(i);
      }
    }
  }
  const int w = std::max(1, params.bump_ring_cells);
  ws.mask2.assign(static_cast<std::size_t>(n), 0);
  std::uint8_t* in_ring = ws.mask2.data();
  std::vector<std::int32_t> ring;
  for (std::size_t k = 0; k < m; ++k) {
    if (!check[k]) continue;
    if (k % 256 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    const std::int32_t* cs = cells.data() + offsets[k];
    const std::int64_t count = offsets[k + 1] - offsets[k];
    const int r0 = cs[0] / cols, c0 = cs[0] % cols;
    PlaneFitSums sums;
    internal::GatherRing(
        std::span<const std::int32_t>(cs, static_cast<std::size_t>(count)), rows, cols, w, d,
        [&](std::int32_t j) { return !rise[j] && !in_ring[j] && !IsMissing(d[j]); },
        [&](std::int32_t j) { in_ring[j] = 1; }, ring, sums);
    for (std::int32_t j : ring) in_ring[j] = 0;
    if (sums.n < 3) continue;  // no ground around it to compare with: leave it to the slope test
    double a = 0, b = 0, c = sums.sz / sums.n;
    (void)sums.Solve(&a, &b, &c);
    double above = 0;
    for (std::int64_t q = 0; q < count; ++q) {
      const int r = cs[q] / cols, cc = cs[q] % cols;
      above += d[cs[q]] - (a * (cc - c0) + b * (r0 - r) + c);
    }
    placed[k] = above / static_cast<double>(count) > params.max_rise_m;
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status BuildGroundHistory(std::span<const Layer* const> days, double cell_size,
                                const GroundParams& params, GroundWorkspace& ws,
                                GroundHistory& out, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  out.flights = 0;
  out.estimate.Reset(0, 0);
  out.age.clear();
  for (const Layer* d : days) {
    if (d == nullptr || d->rows() != days[0]->rows() || d->cols() != days[0]->cols()) {
      return absl::InvalidArgumentError("ground history: day grounds differ in size or are null");
    }
  }
  for (const Layer* d : days) {
    DIGMAP_RETURN_IF_ERROR(FoldGroundHistory(*d, cell_size, params, ws, out, cancel));
  }
  return absl::OkStatus();
}

absl::Status FoldGroundHistory(const Layer& day, double cell_size, const GroundParams& params,
                               GroundWorkspace& ws, GroundHistory& h, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (h.flights == 0) {
    h.estimate = day;
    h.age.resize(static_cast<std::size_t>(day.size()));
    const float* d = day.data();
    for (std::int64_t i = 0; i < day.size(); ++i) {
      h.age[static_cast<std::size_t>(i)] = IsMissing(d[i]) ? kAgeNever : 0;
    }
    h.flights = 1;
    return absl::OkStatus();
  }
  if (h.estimate.rows() != day.rows() || h.estimate.cols() != day.cols() ||
      h.age.size() != static_cast<std::size_t>(day.size())) {
    return absl::InvalidArgumentError("ground history: the day ground is of another size");
  }
  const BlockGrid bg = MakeBlocks(day.rows(), day.cols(), cell_size, params);
  DIGMAP_RETURN_IF_ERROR(BlockTrend(day, h, bg, params, ws, cancel));
  // Cells first seen now: their age becomes 0 through `replace`.
  (void)Advance(day, bg, ws.trend, /*replace=*/true, h);
  ++h.flights;
  return absl::OkStatus();
}

void LimitGroundHistory(const GroundHistory& from, int window, GroundHistory& to) {
  to.flights = window > 0 ? std::min(from.flights, window) : from.flights;
  if (to.estimate.rows() != from.estimate.rows() || to.estimate.cols() != from.estimate.cols()) {
    to.estimate.Reset(from.estimate.rows(), from.estimate.cols());
  }
  to.age.resize(from.age.size());
  const std::size_t n = from.age.size();
  const float* fe = from.estimate.data();
  const std::uint8_t* fa = from.age.data();
  float* te = to.estimate.data();
  std::uint8_t* ta = to.age.data();
  if (window <= 0 || window > kAgeMax) {
    std::copy(fe, fe + n, te);
    std::copy(fa, fa + n, ta);
    return;
  }
  const auto limit = static_cast<std::uint8_t>(window);
  for (std::size_t i = 0; i < n; ++i) {
    const bool keep = fa[i] < limit;
    te[i] = keep ? fe[i] : kMissing;
    ta[i] = keep ? fa[i] : kAgeNever;
  }
}

absl::StatusOr<HistoryStats> ApplyGroundHistory(const Layer& surface, Layer& day_ground,
                                                double cell_size, const GroundParams& params,
                                                GroundWorkspace& ws, GroundHistory& history,
                                                const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  HistoryStats stats;
  if (history.flights == 0) return stats;
  const int rows = day_ground.rows(), cols = day_ground.cols();
  if (history.estimate.rows() != rows || history.estimate.cols() != cols ||
      history.age.size() != static_cast<std::size_t>(day_ground.size()) ||
      surface.rows() != rows || surface.cols() != cols) {
    return absl::InvalidArgumentError("ground history and day ground differ in size");
  }
  const std::int64_t n = day_ground.size();
  if (n > std::numeric_limits<std::int32_t>::max())
    return absl::InvalidArgumentError("grid too large for int32 cell indices");
  const BlockGrid bg = MakeBlocks(rows, cols, cell_size, params);
  DIGMAP_RETURN_IF_ERROR(BlockTrend(day_ground, history, bg, params, ws, cancel));
  // Rises: today's ground above the estimate (moved by the trend where it is older than the
  // previous flight) by more than max_rise_m.
  float* d = day_ground.data();
  const float* e = history.estimate.data();
  ws.mask.assign(static_cast<std::size_t>(n), 0);
  std::uint8_t* rise = ws.mask.data();
  std::int64_t rising = 0;
  RowTrend rt(ws.trend, bg, cols);
  for (int r = 0; r < rows; ++r) {
    const std::int64_t base = static_cast<std::int64_t>(r) * cols;
    if (!rt.all_zero()) rt.SetRow(r);
    for (int c = 0; c < cols; ++c) {
      const std::int64_t i = base + c;
      if (IsMissing(d[i]) || IsMissing(e[i])) continue;
      const float predicted =
          e[i] + (history.age[static_cast<std::size_t>(i)] > 0 && !rt.all_zero() ? rt.At(c) : 0.0f);
      if (d[i] - predicted > params.max_rise_m) {
        rise[i] = 1;
        ++rising;
      }
    }
  }
  if (rising > 0) {
    // 8-connected components of the risen cells; large ones are a fill lift.
    ws.parent.resize(static_cast<std::size_t>(n));
    std::int32_t* p = ws.parent.data();
    for (int r = 0; r < rows; ++r) {
      if (r % 64 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
      const std::int64_t base = static_cast<std::int64_t>(r) * cols;
      for (int c = 0; c < cols; ++c) {
        const std::int32_t i = static_cast<std::int32_t>(base + c);
        if (!rise[i]) continue;
        p[i] = -1;
        if (c > 0 && rise[i - 1]) internal::Union(p, i, i - 1);
        if (r > 0) {
          const std::int32_t j = i - cols;
          if (c > 0 && rise[j - 1]) internal::Union(p, i, j - 1);
          if (rise[j]) internal::Union(p, i, j);
          if (c + 1 < cols && rise[j + 1]) internal::Union(p, i, j + 1);
        }
      }
    }
    // Per component: is it shaped like something placed (flanks at the angle of repose) or
    // like terrain (a regraded plane, a fill lift: smooth)?
    const double accept_cells = std::ceil(params.rise_accept_m2 / (cell_size * cell_size));
    std::vector<std::int32_t> roots;
    for (std::int64_t i = 0; i < n; ++i) {
      if (rise[i] && p[i] < 0) roots.push_back(static_cast<std::int32_t>(i));
    }
    std::vector<std::vector<float>> slopes(roots.size());
    for (std::int64_t i = 0; i < n; ++i) {
      if (i % kCancelStride == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
      if (!rise[i]) continue;
      const std::int32_t root = internal::Find(p, static_cast<std::int32_t>(i));
      const auto k = static_cast<std::size_t>(
          std::lower_bound(roots.begin(), roots.end(), root) - roots.begin());
      const double incl = internal::CellInclinationDeg(surface, cell_size, static_cast<int>(i / cols),
                                                       static_cast<int>(i % cols),
                                                       params.min_fit_cells);
      if (!std::isnan(incl)) slopes[k].push_back(static_cast<float>(incl));
    }
    std::vector<char> placed(roots.size(), 0);
    for (std::size_t k = 0; k < roots.size(); ++k) {
      if (-p[roots[k]] >= accept_cells || slopes[k].empty()) continue;
      std::vector<float>& v = slopes[k];
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      placed[k] = v[v.size() / 2] >= params.bump_min_flank_deg;
    }
    DIGMAP_RETURN_IF_ERROR(MarkProtrudingRises(day_ground, rise, p, roots, accept_cells, params,
                                               ws, placed, cancel));
    for (std::int64_t i = 0; i < n; ++i) {
      if (!rise[i]) continue;
      const std::int32_t root = internal::Find(p, static_cast<std::int32_t>(i));
      const auto k = static_cast<std::size_t>(
          std::lower_bound(roots.begin(), roots.end(), root) - roots.begin());
      if (placed[k]) {
        d[i] = kMissing;
        ++stats.refused_cells;
      } else {
        ++stats.accepted_rise_cells;
      }
    }
  }
  stats.moved_cells = Advance(day_ground, bg, ws.trend, /*replace=*/false, history);
  return stats;
}

}  // namespace digmap::ground
