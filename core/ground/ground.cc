// Day ground by inclination + region growing, height above ground, the whole ground chain.
#include "core/ground/ground.h"

#include "core/grid/plane_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/ground/dem_layers.h"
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

// Writes flat[i] = 1 where the local plane's slope is below the threshold. Interior cells
// with a full window use the closed form of the symmetric 3x3 fit.
absl::Status ComputeFlatMask(const Layer& s, double cell_size, const GroundParams& params,
                             std::uint8_t* flat, const CancelToken& cancel) {
  const int rows = s.rows(), cols = s.cols();
  const double tan_max = std::tan(params.max_inclination_deg * kDegToRad);
  // Per-cell slope squared threshold; closed form sums are 6x the per-cell slope.
  const double lim_cells2 = tan_max * tan_max * cell_size * cell_size;
  const float lim_sum2 = static_cast<float>(36.0 * lim_cells2);
  auto general = [&](int r, int c) -> std::uint8_t {
    double gx = 0, gy = 0;
    if (!FitSlopeGeneral(s, r, c, params.min_fit_cells, &gx, &gy)) return 0;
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

bool ValidCellSize(double cell_size) { return cell_size > 0.0 && std::isfinite(cell_size); }

}  // namespace

absl::Status GroundParams::Validate() const {
  if (!(max_inclination_deg > 0.0 && max_inclination_deg < 90.0))
    return absl::InvalidArgumentError("max_inclination_deg must be in (0, 90)");
  if (min_fit_cells < 3 || min_fit_cells > 9)
    return absl::InvalidArgumentError("min_fit_cells must be in [3, 9]");
  if (!(step_margin_m >= 0.0) || !std::isfinite(step_margin_m))
    return absl::InvalidArgumentError("step_margin_m must be finite and >= 0");
  if (!(consistency_sigmas > 0.0) || !std::isfinite(consistency_sigmas))
    return absl::InvalidArgumentError("consistency_sigmas must be finite and > 0");
  if (!(min_sigma_m >= 0.0) || !std::isfinite(min_sigma_m))
    return absl::InvalidArgumentError("min_sigma_m must be finite and >= 0");
  if (min_days_for_consistency < 2)
    return absl::InvalidArgumentError("min_days_for_consistency must be >= 2");
  if (max_sigma_samples < 1) return absl::InvalidArgumentError("max_sigma_samples must be >= 1");
  if (ring_width < 1 || ring_width > 16)
    return absl::InvalidArgumentError("ring_width must be in [1, 16]");
  if (max_hole_cells < 0) return absl::InvalidArgumentError("max_hole_cells must be >= 0");
  return absl::OkStatus();
}

std::size_t GroundWorkspace::BytesHeld() const {
  return parent.capacity() * sizeof(std::int32_t) + mask.capacity() +
         list.capacity() * sizeof(std::int32_t) + offsets.capacity() * sizeof(std::int32_t) +
         samples.capacity() * sizeof(float) + values.capacity() * sizeof(float);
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
  DIGMAP_RETURN_IF_ERROR(ComputeFlatMask(surface, cell_size, params, flat, cancel));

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
  best_size = -p[best];
  std::fill(g, g + best, kMissing);
  // Forward compression (parents precede children) fused with the output.
  for (std::int64_t i = best; i < n; ++i) {
    float out = kMissing;
    if (flat[i]) {
      std::int32_t q = p[i];
      if (q >= 0 && p[q] >= 0) p[i] = q = p[q];
      if (i == best || q == best) out = s[i];
    }
    g[i] = out;
  }
  return static_cast<std::int64_t>(best_size);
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

absl::StatusOr<GroundResult> EstimateGround(std::span<const LayeredRaster* const> days,
                                            const GroundParams& params, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (days.empty()) return absl::InvalidArgumentError("EstimateGround: no days");
  std::vector<DemLayers> dems;
  for (const LayeredRaster* day : days) {
    if (day == nullptr) return absl::InvalidArgumentError("EstimateGround: null day");
    if (!(day->grid() == days[0]->grid()))
      return absl::InvalidArgumentError("EstimateGround: days are on different grids");
    DIGMAP_ASSIGN_OR_RETURN(DemLayers d, ResolveDemLayers(*day));
    dems.push_back(d);
  }
  const double cell = days[0]->grid().cell_size;
  GroundResult out;
  GroundWorkspace ws;
  out.day_grounds.resize(days.size());
  for (std::size_t k = 0; k < days.size(); ++k) {
    DIGMAP_ASSIGN_OR_RETURN(std::int64_t cells, ExtractDayGround(*dems[k].lowest, cell, params, ws,
                                                                 out.day_grounds[k], cancel));
    (void)cells;
  }
  std::vector<Layer*> grounds;
  for (Layer& g : out.day_grounds) grounds.push_back(&g);
  if (days.size() >= 2) {
    DIGMAP_ASSIGN_OR_RETURN(out.consistency, ApplyMultiDayConsistency(grounds, params, ws, cancel));
  } else {
    out.consistency.dropped_per_day.assign(1, 0);
  }
  std::vector<const Layer*> cgrounds(grounds.begin(), grounds.end());
  DIGMAP_RETURN_IF_ERROR(FuseGrounds(cgrounds, out.fused));
  std::vector<const Layer*> measured;
  for (const DemLayers& d : dems) measured.push_back(d.top);
  DIGMAP_ASSIGN_OR_RETURN(out.holes,
                          FillGroundHoles(out.fused, cell, params, ws, measured, cancel));
  out.height_above_ground.resize(days.size());
  for (std::size_t k = 0; k < days.size(); ++k) {
    DIGMAP_RETURN_IF_ERROR(ComputeHeightAboveGround(*dems[k].top, out.day_grounds[k], out.fused,
                                                    out.height_above_ground[k]));
  }
  return out;
}

}  // namespace digmap::ground
