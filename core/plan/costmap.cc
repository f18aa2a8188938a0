// The planning costmap.
#include "core/plan/costmap.h"

#include <algorithm>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/fuse/edt.h"

namespace digmap::plan {

absl::Status CostmapParams::Validate() const {
  if (!(inflation_radius_m >= 0.0 && inflation_radius_m <= 100.0))
    return absl::InvalidArgumentError(absl::StrCat(
        "CostmapParams.inflation_radius_m must be in [0, 100], got ", inflation_radius_m));
  if (!(max_slope_deg > 0.0 && max_slope_deg <= 90.0))
    return absl::InvalidArgumentError(
        absl::StrCat("CostmapParams.max_slope_deg must be in (0, 90], got ", max_slope_deg));
  if (!(semantic_weight >= 0.0 && std::isfinite(semantic_weight)))
    return absl::InvalidArgumentError(absl::StrCat(
        "CostmapParams.semantic_weight must be finite and >= 0, got ", semantic_weight));
  for (float w : class_weights)
    if (!(w >= 0.0f && std::isfinite(w)))
      return absl::InvalidArgumentError("CostmapParams.class_weights must be finite and >= 0");
  if (!(occupied_threshold > 0.0f && occupied_threshold <= 1.0f))
    return absl::InvalidArgumentError(absl::StrCat(
        "CostmapParams.occupied_threshold must be in (0, 1], got ", occupied_threshold));
  if (!(off_road_cost >= 0.0 && std::isfinite(off_road_cost)))
    return absl::InvalidArgumentError(
        absl::StrCat("CostmapParams.off_road_cost must be finite and >= 0, got ", off_road_cost));
  return absl::OkStatus();
}

absl::StatusOr<Costmap> Costmap::Build(const SiteGrid& grid, const ObstacleInputs& obstacles,
                                       const fuse::SemanticMap* semantic,
                                       const CostmapParams& params, const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(grid.Validate());
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (!obstacles.objects) return absl::InvalidArgumentError("Costmap: no object layer");
  if (obstacles.objects->rows() != grid.rows || obstacles.objects->cols() != grid.cols)
    return absl::InvalidArgumentError(
        absl::StrCat("Costmap: object layer is ", obstacles.objects->rows(), "x",
                     obstacles.objects->cols(), ", grid ", grid.rows, "x", grid.cols));
  if (obstacles.slope_deg &&
      (obstacles.slope_deg->rows() != grid.rows || obstacles.slope_deg->cols() != grid.cols))
    return absl::InvalidArgumentError("Costmap: slope layer does not match the grid");
  if (semantic && (semantic->grid.rows != grid.rows || semantic->grid.cols != grid.cols))
    return absl::InvalidArgumentError("Costmap: semantic map does not match the grid");
  if (obstacles.surface &&
      (obstacles.surface->rows() != grid.rows || obstacles.surface->cols() != grid.cols))
    return absl::InvalidArgumentError("Costmap: surface layer does not match the grid");

  Costmap m;
  m.grid_ = grid;
  m.params_ = params;
  const int rows = grid.rows, cols = grid.cols, stride = cols + 2;
  const std::size_t n = static_cast<std::size_t>(rows) * cols;
  const std::size_t np = static_cast<std::size_t>(rows + 2) * stride;
  m.flags_.assign(np, kLethal);
  m.cost_.assign(np, kLethalCost);

  // Obstacles.
  std::vector<std::uint8_t> obstacle(n, 0);
  for (int r = 0; r < rows; ++r) {
    const float* o = obstacles.objects->row_ptr(r);
    const float* s = obstacles.slope_deg ? obstacles.slope_deg->row_ptr(r) : nullptr;
    std::uint8_t* f = m.flags_.data() + static_cast<std::size_t>(r + 1) * stride + 1;
    for (int c = 0; c < cols; ++c) {
      std::uint8_t v = 0;
      if (o[c] >= obstacles.object_threshold) v |= kObject;
      if (s && s[c] > params.max_slope_deg) v |= kSteep;
      f[c] = v;
      obstacle[static_cast<std::size_t>(r) * cols + c] = v != 0;
    }
  }
  DIGMAP_RETURN_IF_ERROR(cancel.Check());
  // Clearance by an exact EDT, lethal inflation from it.
  std::vector<float> d2;
  fuse::EdtWorkspace edt;
  edt.SquaredEdt(obstacle.data(), rows, cols, d2);
  obstacle.clear();
  obstacle.shrink_to_fit();
  DIGMAP_RETURN_IF_ERROR(cancel.Check());
  m.clearance_.resize(n);
  const double infl_cells = params.inflation_radius_m / grid.cell_size;
  const float infl2 = static_cast<float>(infl_cells * infl_cells);
  for (int r = 0; r < rows; ++r) {
    std::uint8_t* f = m.flags_.data() + static_cast<std::size_t>(r + 1) * stride + 1;
    float* cst = m.cost_.data() + static_cast<std::size_t>(r + 1) * stride + 1;
    const float* q = d2.data() + static_cast<std::size_t>(r) * cols;
    float* cl = m.clearance_.data() + static_cast<std::size_t>(r) * cols;
    for (int c = 0; c < cols; ++c) {
      cl[c] = q[c] >= fuse::kNoSeed ? 1e9f : std::sqrt(q[c]) * static_cast<float>(grid.cell_size);
      const bool lethal = (f[c] & (kObject | kSteep)) || q[c] <= infl2;
      if (lethal) f[c] |= kLethal;
      cst[c] = lethal ? kLethalCost : 1.0f;
    }
  }
  d2.clear();
  d2.shrink_to_fit();
  DIGMAP_RETURN_IF_ERROR(cancel.Check());

  // Roads from the orthophoto: flagged, and the cells known to be off road cost more.
  if (obstacles.surface) {
    const auto extra = static_cast<float>(params.off_road_cost);
    for (int r = 0; r < rows; ++r) {
      const float* sc = obstacles.surface->row_ptr(r);
      std::uint8_t* f = m.flags_.data() + static_cast<std::size_t>(r + 1) * stride + 1;
      float* cst = m.cost_.data() + static_cast<std::size_t>(r + 1) * stride + 1;
      for (int c = 0; c < cols; ++c) {
        if (sc[c] == obstacles.road_class) {
          f[c] |= kRoad;
        } else if (!std::isnan(sc[c])) {
          cst[c] += extra;  // inf stays inf
        }
      }
    }
  }

  // Semantic soft cost and frequently occupied areas, tile by tile over present tiles.
  if (semantic) {
    for (ObjectClass oc : kAllObjectClasses) {
      const float w = params.class_weights[ToIndex(oc)];
      if (w <= 0.0f) continue;
      const fuse::FusedField& field = semantic->field(oc);
      if (field.empty()) continue;
      const float ws = static_cast<float>(params.semantic_weight) * w;
      for (int ty = 0; ty < field.tiles_y(); ++ty) {
        for (int tx = 0; tx < field.tiles_x(); ++tx) {
          const float* t = field.Tile(ty, tx);
          if (!t) continue;
          const int r0 = ty * fuse::kTileSize, c0 = tx * fuse::kTileSize;
          for (int r = r0; r < std::min(rows, r0 + fuse::kTileSize); ++r) {
            const std::size_t base = static_cast<std::size_t>(r + 1) * stride + 1;
            const float* tr = t + static_cast<std::size_t>(r - r0) * fuse::kTileSize;
            for (int c = c0; c < std::min(cols, c0 + fuse::kTileSize); ++c) {
              const float v = tr[c - c0];
              if (v <= 0.0f) continue;
              if (v >= params.occupied_threshold) m.flags_[base + c] |= kOccupied;
              m.cost_[base + c] += ws * v;  // inf stays inf
            }
          }
        }
      }
      DIGMAP_RETURN_IF_ERROR(cancel.Check());
    }
  }

  for (float v : m.cost_)
    if (v != kLethalCost) m.max_cost_ = std::max(m.max_cost_, v);

  // Reachability components over non-lethal cells.
  try {
    cv::Mat free_mask(rows, cols, CV_8U);
    for (int r = 0; r < rows; ++r) {
      std::uint8_t* p = free_mask.ptr<std::uint8_t>(r);
      const std::uint8_t* f = m.flags_.data() + static_cast<std::size_t>(r + 1) * stride + 1;
      for (int c = 0; c < cols; ++c) p[c] = (f[c] & kLethal) ? 0 : 1;
    }
    cv::Mat labels;
    cv::connectedComponents(free_mask, labels, 8, CV_32S);
    m.component_.resize(n);
    for (int r = 0; r < rows; ++r)
      std::copy_n(labels.ptr<std::int32_t>(r), cols,
                  m.component_.data() + static_cast<std::size_t>(r) * cols);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("Costmap: OpenCV connectedComponents: ", e.what()));
  }
  return m;
}

Layer Costmap::CostLayer(bool semantic) const {
  Layer out(grid_.rows, grid_.cols, 0.0f);
  for (int r = 0; r < grid_.rows; ++r)
    for (int c = 0; c < grid_.cols; ++c) out.at(r, c) = semantic ? Cost({r, c}) : PlainCost({r, c});
  return out;
}

Layer SlopeDegrees(const Layer& height, double cell_size) {
  Layer out(height.rows(), height.cols(), kMissing);
  auto grad = [&](float lo, float mid, float hi) -> double {
    if (!IsMissing(lo) && !IsMissing(hi)) return (hi - lo) / (2.0 * cell_size);
    if (!IsMissing(hi) && !IsMissing(mid)) return (hi - mid) / cell_size;
    if (!IsMissing(lo) && !IsMissing(mid)) return (mid - lo) / cell_size;
    return std::numeric_limits<double>::quiet_NaN();
  };
  for (int r = 0; r < height.rows(); ++r) {
    for (int c = 0; c < height.cols(); ++c) {
      const float z = height.at(r, c);
      if (IsMissing(z)) continue;
      const float w = c > 0 ? height.at(r, c - 1) : kMissing;
      const float e = c + 1 < height.cols() ? height.at(r, c + 1) : kMissing;
      const float nn = r > 0 ? height.at(r - 1, c) : kMissing;
      const float s = r + 1 < height.rows() ? height.at(r + 1, c) : kMissing;
      const double gx = grad(w, z, e), gy = grad(s, z, nn);
      if (std::isnan(gx) && std::isnan(gy)) continue;
      const double g = std::hypot(std::isnan(gx) ? 0.0 : gx, std::isnan(gy) ? 0.0 : gy);
      out.at(r, c) = static_cast<float>(std::atan(g) * 180.0 / M_PI);
    }
  }
  return out;
}

Layer SmoothedSlopeDegrees(const Layer& height, double cell_size, double window_m) {
  const int half = std::max(1, static_cast<int>(std::lround(window_m / cell_size)) / 2);
  const int rows = height.rows(), cols = height.cols();
  // Separable box mean over valid cells: sums and counts along rows, then along columns.
  std::vector<double> sum(static_cast<std::size_t>(rows) * cols, 0.0);
  std::vector<int> cnt(static_cast<std::size_t>(rows) * cols, 0);
  for (int r = 0; r < rows; ++r) {
    double acc = 0.0;
    int n = 0;
    const float* row = height.row_ptr(r);
    for (int c = -half; c < cols; ++c) {
      const int add = c + half, sub = c - half - 1;
      if (add < cols && !IsMissing(row[add])) acc += row[add], ++n;
      if (sub >= 0 && !IsMissing(row[sub])) acc -= row[sub], --n;
      if (c >= 0) {
        sum[static_cast<std::size_t>(r) * cols + c] = acc;
        cnt[static_cast<std::size_t>(r) * cols + c] = n;
      }
    }
  }
  Layer smooth(rows, cols, kMissing);
  std::vector<double> col_sum(cols, 0.0);
  std::vector<int> col_cnt(cols, 0);
  for (int r = -half; r < rows; ++r) {
    const int add = r + half, sub = r - half - 1;
    for (int c = 0; c < cols; ++c) {
      if (add < rows) {
        col_sum[c] += sum[static_cast<std::size_t>(add) * cols + c];
        col_cnt[c] += cnt[static_cast<std::size_t>(add) * cols + c];
      }
      if (sub >= 0) {
        col_sum[c] -= sum[static_cast<std::size_t>(sub) * cols + c];
        col_cnt[c] -= cnt[static_cast<std::size_t>(sub) * cols + c];
      }
      if (r >= 0 && col_cnt[c] > 0 && !IsMissing(height.at(r, c))) {
        smooth.at(r, c) = static_cast<float>(col_sum[c] / col_cnt[c]);
      }
    }
  }
  return SlopeDegrees(smooth, cell_size);
}

}  // namespace digmap::plan
