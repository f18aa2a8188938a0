// Day ground by inclination + region growing, height above ground, the whole ground chain.
#include "core/ground/ground.h"

#include "core/grid/plane_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/ground/dem_layers.h"
#include "core/ground/slope_mask.h"
#include "core/ground/union_find.h"

namespace digmap::ground {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
constexpr int kCancelRowStride = 64;

// Slope of the least-squares plane through the valid cells of the 3x3 window around (r, c),
// in height per cell along x (east) and y (north). False when the fit is impossible (centre
// missing, fewer than min_cells valid, or all valid cells collinear).
bool FitSlopeGeneral(const Layer& s, int r, int c, int min_cells, double* gx, double* gy) {
  if (std::isnan(s.at(r, c))) return false;
  const double z0 = s.at(r, c);
  PlaneFitSums sums;
  for (int dr = -1; dr <= 1; ++dr) {
    const int rr = r + dr;
    if (rr < 0 || rr >= s.rows()) continue;
    for (int dc = -1; dc <= 1; ++dc) {
      const int cc = c + dc;
      if (cc < 0 || cc >= s.cols()) continue;
      const float v = s.at(rr, cc);
      if (!std::isnan(v)) sums.Add(dc, -dr, v - z0);
    }
  }
  if (sums.n < min_cells) return false;
  return sums.Solve(gx, gy);
}

}  // namespace

namespace internal {

absl::Status ComputeSlopeMask(const Layer& s, double cell_size, double max_deg, int min_fit_cells,
                              std::uint8_t* flat, const CancelToken& cancel) {
  const int rows = s.rows(), cols = s.cols();
  const double tan_max = std::tan(max_deg * kDegToRad);
  // Per-cell slope squared threshold; closed form sums are 6x the per-cell slope.
  const double lim_cells2 = tan_max * tan_max * cell_size * cell_size;
  const float lim_sum2 = static_cast<float>(36.0 * lim_cells2);
  auto general = [&](int r, int c) -> std::uint8_t {
    double gx = 0, gy = 0;
    if (!FitSlopeGeneral(s, r, c, min_fit_cells, &gx, &gy)) return 0;
    return gx * gx + gy * gy < lim_cells2 ? 1 : 0;
  };
  for (int r = 0; r < rows; ++r) {
    if (r % kCancelRowStride == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    std::uint8_t* out = flat + static_cast<std::int64_t>(r) * cols;
    if (r == 0 || r == rows - 1 || cols < 3) {
      for (int c = 0; c < cols; ++c) out[c] = general(r, c);
      continue;
    }
    const float* up = s.row_ptr(r - 1);
    const float* mid = s.row_ptr(r);
    const float* dn = s.row_ptr(r + 1);
    out[0] = general(r, 0);
    for (int c = 1; c < cols - 1; ++c) {
      // x: east; y: north (row r-1 is north).
      const float a = (up[c + 1] + mid[c + 1] + dn[c + 1]) - (up[c - 1] + mid[c - 1] + dn[c - 1]);
      const float b = (up[c - 1] + up[c] + up[c + 1]) - (dn[c - 1] + dn[c] + dn[c + 1]);
      const float g2 = a * a + b * b;
      // Every neighbour appears in a or b, so finite a, b and centre = full window.
      if (std::isfinite(g2) && !std::isnan(mid[c])) {
        out[c] = g2 < lim_sum2 ? 1 : 0;
      } else {
        out[c] = general(r, c);
      }
    }
    out[cols - 1] = general(r, cols - 1);
  }
  return absl::OkStatus();
}

double CellInclinationDeg(const Layer& surface, double cell_size, int row, int col,
                          int min_fit_cells) {
  double gx = 0, gy = 0;
  if (!FitSlopeGeneral(surface, row, col, min_fit_cells, &gx, &gy)) return std::nan("");
  return std::atan(std::sqrt(gx * gx + gy * gy) / cell_size) / kDegToRad;
}

}  // namespace internal

namespace {

bool ValidCellSize(double cell_size) { return cell_size > 0.0 && std::isfinite(cell_size); }

}  // namespace

absl::Status GroundParams::Validate() const {
  if (!(max_inclination_deg > 0.0 && max_inclination_deg < 90.0))
    return absl::InvalidArgumentError("max_inclination_deg must be in (0, 90)");
  if (min_fit_cells < 3 || min_fit_cells > 9)
    return absl::InvalidArgumentError("min_fit_cells must be in [3, 9]");
  if (!(step_margin_m >= 0.0) || !std::isfinite(step_margin_m))
    return absl::InvalidArgumentError("step_margin_m must be finite and >= 0");
  if (ring_width < 1 || ring_width > 16)
    return absl::InvalidArgumentError("ring_width must be in [1, 16]");
  if (max_hole_cells < 0) return absl::InvalidArgumentError("max_hole_cells must be >= 0");
  auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!finite_nonneg(extra_region_min_m2) || !finite_nonneg(extra_region_margin_m) ||
      !finite_nonneg(extra_region_max_rise_m) || !finite_nonneg(plateau_min_m2))
    return absl::InvalidArgumentError("extra_region_* and plateau_min_m2 must be finite and >= 0");
  if (!(bump_slope_deg > 0.0 && bump_slope_deg < max_inclination_deg))
    return absl::InvalidArgumentError("bump_slope_deg must be in (0, max_inclination_deg)");
  if (!finite_nonneg(bump_min_rise_m) || !(bump_max_top_share >= 0.0 && bump_max_top_share <= 1.0) ||
      !finite_nonneg(bump_max_area_m2) || !finite_nonneg(bump_max_extent_m) ||
      !(bump_min_flank_deg >= 0.0 && bump_min_flank_deg < 90.0))
    return absl::InvalidArgumentError("bump_* must be finite, >= 0, top share <= 1");
  if (bump_ring_cells < 1 || bump_ring_cells > 8)
    return absl::InvalidArgumentError("bump_ring_cells must be in [1, 8]");
  if (!(max_rise_m > 0.0) || !std::isfinite(max_rise_m) || !finite_nonneg(rise_accept_m2))
    return absl::InvalidArgumentError("max_rise_m must be > 0, rise_accept_m2 >= 0");
  if (!(trend_block_m > 0.0) || !std::isfinite(trend_block_m) || trend_min_samples < 1 ||
      !finite_nonneg(max_trend_m))
    return absl::InvalidArgumentError("trend_block_m must be > 0, trend_min_samples >= 1");
  if (!finite_nonneg(max_gap_fill_m))
    return absl::InvalidArgumentError("max_gap_fill_m must be finite and >= 0");
  return absl::OkStatus();
}

std::size_t GroundWorkspace::BytesHeld() const {
  return parent.capacity() * sizeof(std::int32_t) + mask.capacity() +
         list.capacity() * sizeof(std::int32_t) + offsets.capacity() * sizeof(std::int32_t) +
         samples.capacity() * sizeof(float) + values.capacity() * sizeof(float) +
         labels.capacity() * sizeof(std::int32_t) + mask2.capacity() +
         trend.capacity() * sizeof(float);
}

const char* GroundSourceName(GroundSource s) {
  switch (s) {
    case GroundSource::kNone:
      return "none";
    case GroundSource::kObserved:
      return "observed";
    case GroundSource::kEarlierFlight:
      return "earlier_flight";
    case GroundSource::kPlane:
      return "plane";
    case GroundSource::kNearest:
      return "nearest";
  }
  return "invalid";
}

absl::StatusOr<Layer> ComputeInclination(const Layer& surface, double cell_size,
                                         const GroundParams& params) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (!ValidCellSize(cell_size)) return absl::InvalidArgumentError("cell_size must be > 0");
  Layer out(surface.rows(), surface.cols());
  for (int r = 0; r < surface.rows(); ++r) {
    for (int c = 0; c < surface.cols(); ++c) {
      double gx = 0, gy = 0;
      if (FitSlopeGeneral(surface, r, c, params.min_fit_cells, &gx, &gy)) {
        out.at(r, c) =
            static_cast<float>(std::atan(std::sqrt(gx * gx + gy * gy) / cell_size) / kDegToRad);
      }
    }
  }
  return out;
}

absl::StatusOr<std::int64_t> ExtractDayGround(const Layer& surface, double cell_size,
                                              const GroundParams& params, GroundWorkspace& ws,
                                              Layer& ground, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (!ValidCellSize(cell_size)) return absl::InvalidArgumentError("cell_size must be > 0");
  const int rows = surface.rows(), cols = surface.cols();
  const std::int64_t n = surface.size();
  if (n > std::numeric_limits<std::int32_t>::max())
    return absl::InvalidArgumentError("grid too large for int32 cell indices");
  ws.mask.resize(static_cast<std::size_t>(n));
  ws.parent.resize(static_cast<std::size_t>(n));
  std::uint8_t* flat = ws.mask.data();
  std::int32_t* p = ws.parent.data();
  DIGMAP_RETURN_IF_ERROR(internal::ComputeSlopeMask(surface, cell_size, params.max_inclination_deg,
                                                    params.min_fit_cells, flat, cancel));

  const double tan_max = std::tan(params.max_inclination_deg * kDegToRad);
  const float step_ax = static_cast<float>(cell_size * tan_max + params.step_margin_m);
  const float step_dg =
      static_cast<float>(cell_size * std::sqrt(2.0) * tan_max + params.step_margin_m);
  const float* s = surface.data();
  // Region growing as union-find over flat cells joined to their W, NW, N, NE neighbours;
  // the largest set is tracked on the way (lowest root index on ties).
  std::int32_t best = -1;
  std::int32_t best_size = 0;
  auto join = [&](std::int32_t a, std::int32_t b) {
    const std::int32_t root = internal::Union(p, a, b);
    const std::int32_t size = -p[root];
    if (size > best_size || (size == best_size && root < best)) {
      best_size = size;
      best = root;
    }
  };
  for (int r = 0; r < rows; ++r) {
    if (r % kCancelRowStride == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    const std::int64_t base = static_cast<std::int64_t>(r) * cols;
    for (int c = 0; c < cols; ++c) {
      const std::int32_t i = static_cast<std::int32_t>(base + c);
      if (!flat[i]) continue;
      p[i] = -1;
      if (best_size == 0) {
        best = i;
        best_size = 1;
      }
      const float z = s[i];
      if (c > 0 && flat[i - 1] && std::fabs(z - s[i - 1]) <= step_ax) join(i, i - 1);
      if (r > 0) {
        const std::int32_t j = i - cols;
        if (c > 0 && flat[j - 1] && std::fabs(z - s[j - 1]) <= step_dg) join(i, j - 1);
        if (flat[j] && std::fabs(z - s[j]) <= step_ax) join(i, j);
        if (c + 1 < cols && flat[j + 1] && std::fabs(z - s[j + 1]) <= step_dg) join(i, j + 1);
      }
    }
  }
  // A set's root stays its smallest index, but a root that lost a union is no longer a
  // root: confirm the winner (sizes only grow, so the tracked best is the final largest).
  if (best >= 0 && p[best] >= 0) best = internal::Find(p, best);
  if (ground.rows() != rows || ground.cols() != cols) ground.Reset(rows, cols, kMissing);
  float* g = ground.data();
  if (best < 0) {
    std::fill(g, g + n, kMissing);
    return 0;
  }
  // Forward compression (parents precede children): every flat cell points at its root.
  for (std::int64_t i = 0; i < n; ++i) {
    if (!flat[i]) continue;
    const std::int32_t q = p[i];
    if (q >= 0 && p[q] >= 0) p[i] = p[q];
  }
  auto root_of = [&](std::int64_t i) { return p[i] < 0 ? static_cast<std::int32_t>(i) : p[i]; };
  // Other regions large enough to be a pit floor or a plateau.
  const double cell_area = cell_size * cell_size;
  // Cell counts as doubles: a huge area (a region rule switched off) must not overflow.
  const double extra_min = std::max(1.0, std::ceil(params.extra_region_min_m2 / cell_area));
  const double plateau_min = std::ceil(params.plateau_min_m2 / cell_area);
  std::vector<std::int32_t> accepted = {best};
  struct Candidate {
    std::int32_t root;
    int r0, r1, c0, c1;
    std::vector<float> heights;
  };
  std::vector<Candidate> cands;
  for (std::int64_t i = 0; i < n; ++i) {
    if (flat[i] && p[i] < 0 && i != best && -p[i] >= extra_min) {
      if (-p[i] >= plateau_min) {
        accepted.push_back(static_cast<std::int32_t>(i));
      } else {
        cands.push_back({static_cast<std::int32_t>(i), rows, -1, cols, -1, {}});
      }
    }
  }
  if (!cands.empty()) {
    std::vector<std::int32_t> index_of_root;  // sorted roots -> candidate index
    for (const Candidate& cd : cands) index_of_root.push_back(cd.root);  // ascending already
    for (std::int64_t i = 0; i < n; ++i) {
      if (!flat[i]) continue;
      const std::int32_t root = root_of(i);
      auto it = std::lower_bound(index_of_root.begin(), index_of_root.end(), root);
      if (it == index_of_root.end() || *it != root) continue;
      Candidate& cd = cands[static_cast<std::size_t>(it - index_of_root.begin())];
      const int r = static_cast<int>(i / cols), c = static_cast<int>(i % cols);
      cd.r0 = std::min(cd.r0, r);
      cd.r1 = std::max(cd.r1, r);
      cd.c0 = std::min(cd.c0, c);
      cd.c1 = std::max(cd.c1, c);
      cd.heights.push_back(s[i]);
    }
    const int margin = static_cast<int>(std::ceil(params.extra_region_margin_m / cell_size));
    std::vector<float> around;
    for (Candidate& cd : cands) {
      DIGMAP_RETURN_IF_ERROR(cancel.Check());
      around.clear();
      for (int r = std::max(0, cd.r0 - margin); r <= std::min(rows - 1, cd.r1 + margin); ++r) {
        for (int c = std::max(0, cd.c0 - margin); c <= std::min(cols - 1, cd.c1 + margin); ++c) {
          const std::int64_t i = static_cast<std::int64_t>(r) * cols + c;
          if (flat[i] && root_of(i) == best) around.push_back(s[i]);
        }
      }
      if (around.empty()) continue;
      auto median = [](std::vector<float>& v) {
        std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
        return v[v.size() / 2];
      };
      if (median(cd.heights) <= median(around) + params.extra_region_max_rise_m) {
        accepted.push_back(cd.root);
      }
    }
  }
  std::sort(accepted.begin(), accepted.end());
  std::int64_t count = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    float out = kMissing;
    if (flat[i]) {
      const std::int32_t root = root_of(i);
      if (root == best || (accepted.size() > 1 &&
                           std::binary_search(accepted.begin(), accepted.end(), root))) {
        out = s[i];
        ++count;
      }
    }
    g[i] = out;
  }
  return count;
}

absl::Status ComputeHeightAboveGround(const Layer& top, const Layer& day_ground, const Layer& fused,
                                      Layer& hag) {
  if (day_ground.rows() != top.rows() || day_ground.cols() != top.cols() ||
      fused.rows() != top.rows() || fused.cols() != top.cols()) {
    return absl::InvalidArgumentError("height above ground: layer sizes differ");
  }
  if (hag.rows() != top.rows() || hag.cols() != top.cols())
    hag.Reset(top.rows(), top.cols(), kMissing);  // else every cell is overwritten below
  const float* t = top.data();
  const float* d = day_ground.data();
  const float* f = fused.data();
  float* h = hag.data();
  const std::int64_t n = top.size();
  for (std::int64_t i = 0; i < n; ++i) {
    const float g = std::isnan(d[i]) ? f[i] : d[i];
    h[i] = t[i] - g;
  }
  return absl::OkStatus();
}

namespace {

// Whether cell (r, c) lies in a small hole of today's ground: every cell at Chebyshev
// distance kSmallHoleRing is ground, so the hole fits in the (2 kSmallHoleRing - 1)^2 block
// around it (3 x 3 cells: a one-cell object, a post or a spike, and the non-flat margin
// around it).
constexpr int kSmallHoleRing = 2;

bool InSmallHole(const Layer& day_ground, int r, int c) {
  const int rows = day_ground.rows(), cols = day_ground.cols();
  const int k = kSmallHoleRing;
  if (r < k || c < k || r + k >= rows || c + k >= cols) return false;
  for (int t = -k; t <= k; ++t) {
    if (IsMissing(day_ground.at(r - k, c + t)) || IsMissing(day_ground.at(r + k, c + t)) ||
        IsMissing(day_ground.at(r + t, c - k)) || IsMissing(day_ground.at(r + t, c + k))) {
      return false;
    }
  }
  return true;
}

}  // namespace

absl::Status EstimateFlightGround(const Layer& lowest, const Layer& top,
                                  const EarlierGrounds& earlier, double cell_size,
                                  const GroundParams& params, GroundWorkspace& ws,
                                  FlightGround& out, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (lowest.rows() != top.rows() || lowest.cols() != top.cols()) {
    return absl::InvalidArgumentError("ground: lowest and top surfaces differ in size");
  }
  if (earlier.history != nullptr) {
    const GroundHistory& h = *earlier.history;
    if (h.flights > 0 && (h.estimate.rows() != top.rows() || h.estimate.cols() != top.cols() ||
                          h.age.size() != static_cast<std::size_t>(top.size()))) {
      return absl::InvalidArgumentError("the earlier flights' ground history is of another size");
    }
  }
  for (const Layer* e : earlier.days) {
    if (e == nullptr || e->rows() != top.rows() || e->cols() != top.cols()) {
      return absl::InvalidArgumentError("an earlier flight's ground is missing or of another size");
    }
  }
  out.history = {};
  out.holes = {};
  out.source_cells = {};
  DIGMAP_ASSIGN_OR_RETURN(out.region_cells, ExtractDayGround(lowest, cell_size, params, ws,
                                                             out.day_ground, cancel));
  if (out.region_cells == 0) return absl::FailedPreconditionError("the DEM has no flat ground region");
  DIGMAP_ASSIGN_OR_RETURN(out.bump_cells,
                          RemoveGroundBumps(lowest, cell_size, params, ws, out.day_ground, cancel));
  GroundHistory& history = ws.history;
  // ApplyGroundHistory moves the estimate for today: it works on the workspace's copy.
  if (earlier.history != nullptr) {
    LimitGroundHistory(*earlier.history, earlier.window, history);
  } else {
    DIGMAP_RETURN_IF_ERROR(
        BuildGroundHistory(earlier.days, cell_size, params, ws, history, cancel));
  }
  if (history.flights > 0) {
    DIGMAP_ASSIGN_OR_RETURN(out.history, ApplyGroundHistory(lowest, out.day_ground, cell_size,
                                                            params, ws, history, cancel));
  }
  // Today's ground, else the history's, then the holes.
  const std::int64_t n = top.size();
  if (out.ground.rows() != top.rows() || out.ground.cols() != top.cols()) {
    out.ground.Reset(top.rows(), top.cols(), kMissing);
  }
  out.source.assign(static_cast<std::size_t>(n), static_cast<std::uint8_t>(GroundSource::kNone));
  const float* d = out.day_ground.data();
  const float* h = history.flights > 0 ? history.estimate.data() : nullptr;
  float* g = out.ground.data();
  const int rows = top.rows(), cols = top.cols();
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const std::int64_t i = static_cast<std::int64_t>(r) * cols + c;
      if (!IsMissing(d[i])) {
        g[i] = d[i];
        out.source[i] = static_cast<std::uint8_t>(GroundSource::kObserved);
      } else if (h != nullptr && !IsMissing(h[i])) {
        // A small hole inside today's ground (at most 3 x 3 cells) is left to the hole fill
        // below (today's plane through the ground ring around it): an older flight's value
        // there is as old as its last observation, and a cell that was read low once (a
        // multipath return below the ground) would stand 0.5 m out of today's ground as a
        // speck.
        if (InSmallHole(out.day_ground, r, c)) {
          g[i] = kMissing;
        } else {
          g[i] = h[i];
          out.source[i] = static_cast<std::uint8_t>(GroundSource::kEarlierFlight);
        }
      } else {
        g[i] = kMissing;
      }
    }
  }
  const Layer* measured[] = {&top};
  DIGMAP_ASSIGN_OR_RETURN(out.holes, FillGroundHoles(out.ground, cell_size, params, ws, measured,
                                                     cancel, &out.source));
  for (std::uint8_t src : out.source) ++out.source_cells[src];
  return ComputeHeightAboveGround(top, out.ground, out.ground, out.height_above_ground);
}

absl::StatusOr<std::vector<FlightGround>> EstimateGround(
    std::span<const LayeredRaster* const> days, const GroundParams& params,
    const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (days.empty()) return absl::InvalidArgumentError("EstimateGround: no days");
  std::vector<FlightGround> out(days.size());
  GroundWorkspace ws;
  std::vector<const Layer*> earlier;
  for (std::size_t k = 0; k < days.size(); ++k) {
    if (days[k] == nullptr) return absl::InvalidArgumentError("EstimateGround: null day");
    if (!(days[k]->grid() == days[0]->grid()))
      return absl::InvalidArgumentError("EstimateGround: days are on different grids");
    DIGMAP_ASSIGN_OR_RETURN(DemLayers d, ResolveDemLayers(*days[k]));
    DIGMAP_RETURN_IF_ERROR(EstimateFlightGround(*d.lowest, *d.top, earlier,
                                                days[k]->grid().cell_size, params, ws, out[k],
                                                cancel));
    earlier.push_back(&out[k].day_ground);
  }
  return out;
}

}  // namespace digmap::ground
