// Run-based 8-connected labelling of object cells and their DEM points.
#include "core/segment/clusters.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/ground/union_find.h"

namespace digmap::segment {

absl::Status ClusterParams::Validate() const {
  if (!(min_height_m >= 0.0) || !std::isfinite(min_height_m))
    return absl::InvalidArgumentError("min_height_m must be finite and >= 0");
  if (min_cluster_cells < 1) return absl::InvalidArgumentError("min_cluster_cells must be >= 1");
  if (max_clusters < 1) return absl::InvalidArgumentError("max_clusters must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<std::vector<Cluster>> ExtractClusters(const ground::DemLayers& dem, const Layer& hag,
                                                     const ClusterParams& params,
                                                     ClusterWorkspace& ws,
                                                     const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(params.Validate());
  if (dem.top == nullptr || dem.lowest == nullptr)
    return absl::InvalidArgumentError("ExtractClusters: DEM layers not resolved");
  const int rows = dem.rows(), cols = dem.cols();
  if (hag.rows() != rows || hag.cols() != cols)
    return absl::InvalidArgumentError("ExtractClusters: height_above_ground size differs");
  const float thr = static_cast<float>(params.min_height_m);
  // 1. Runs of object cells per row.
  ws.runs.clear();
  ws.row_start.resize(static_cast<std::size_t>(rows) + 1);
  for (int r = 0; r < rows; ++r) {
    if (r % 64 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    ws.row_start[r] = static_cast<std::int32_t>(ws.runs.size());
    const float* h = hag.row_ptr(r);
    int c = 0;
    while (c < cols) {
      if (!(h[c] > thr)) {
        ++c;
        continue;
      }
      const int c0 = c;
      while (c < cols && h[c] > thr) ++c;
      ws.runs.push_back({r, c0, c - 1});
    }
    if (ws.runs.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() / 2))
      return absl::ResourceExhaustedError("ExtractClusters: too many object runs");
  }
  ws.row_start[rows] = static_cast<std::int32_t>(ws.runs.size());
  const std::int32_t num_runs = static_cast<std::int32_t>(ws.runs.size());
  // 2. Union-find over runs; runs of adjacent rows touch when their columns overlap or meet
  // diagonally.
  ws.parent.assign(static_cast<std::size_t>(num_runs), -1);
  std::int32_t* p = ws.parent.data();
  // Joins the runs of row r with those of row r - dist whose columns come within `dist`
  // (dist 1: overlap or diagonal contact; dist 2 across a single-value row: the same slope
  // of one column per row).
  auto join_rows = [&](int r, int dist) {
    std::int32_t j = ws.row_start[r - dist];
    const std::int32_t jend = ws.row_start[r - dist + 1];
    for (std::int32_t a = ws.row_start[r]; a < ws.row_start[r + 1]; ++a) {
      const auto& run = ws.runs[a];
      while (j < jend && ws.runs[j].c1 < run.c0 - dist) ++j;
      for (std::int32_t k = j; k < jend && ws.runs[k].c0 <= run.c1 + dist; ++k)
        ground::internal::Union(p, a, k);
    }
  };
  for (int r = 1; r < rows; ++r) join_rows(r, 1);
  if (params.bridge_single_value_rows && dem.three_band()) {
    // A row is single-valued when every valid cell has max == min.
    ws.single_row.assign(static_cast<std::size_t>(rows), 1);
    for (int r = 0; r < rows; ++r) {
      const float* mx = dem.top->row_ptr(r);
      const float* mn = dem.lowest->row_ptr(r);
      for (int c = 0; c < cols; ++c) {
        if (mx[c] != mn[c] && !(std::isnan(mx[c]) && std::isnan(mn[c]))) {
          ws.single_row[r] = 0;
          break;
        }
      }
    }
    for (int r = 2; r < rows; ++r) {
      if (ws.single_row[r - 1] && !ws.single_row[r] && !ws.single_row[r - 2]) join_rows(r, 2);
    }
  }
  // 3. Cluster ids in order of the first run; cell counts.
  ws.cluster_of_root.assign(static_cast<std::size_t>(num_runs), -1);
  std::vector<std::int64_t> cell_count;
  for (std::int32_t a = 0; a < num_runs; ++a) {
    std::int32_t root = a;
    if (p[a] >= 0) {
      if (p[p[a]] >= 0) p[a] = p[p[a]];
      root = p[a];
    }
    std::int32_t& id = ws.cluster_of_root[root];
    if (id < 0) {
      id = static_cast<std::int32_t>(cell_count.size());
      cell_count.push_back(0);
    }
    cell_count[id] += ws.runs[a].c1 - ws.runs[a].c0 + 1;
  }
  // Keep the clusters large enough; map old id -> output index.
  std::vector<std::int32_t> out_index(cell_count.size(), -1);
  std::vector<Cluster> clusters;
  for (std::size_t id = 0; id < cell_count.size(); ++id) {
    if (cell_count[id] < params.min_cluster_cells) continue;
    out_index[id] = static_cast<std::int32_t>(clusters.size());
    clusters.emplace_back();
    clusters.back().cells.reserve(static_cast<std::size_t>(cell_count[id]));
    clusters.back().points.reserve(static_cast<std::size_t>(cell_count[id]));
  }
  if (static_cast<std::int64_t>(clusters.size()) > params.max_clusters) {
    return absl::ResourceExhaustedError(
        absl::StrCat("ExtractClusters: ", clusters.size(), " clusters exceed max_clusters"));
  }
  // 4. Cells and points, row-major.
  for (std::int32_t a = 0; a < num_runs; ++a) {
    if (a % 4096 == 0) DIGMAP_RETURN_IF_ERROR(cancel.Check());
    const std::int32_t root = p[a] >= 0 ? p[a] : a;
    const std::int32_t out = out_index[ws.cluster_of_root[root]];
    if (out < 0) continue;
    Cluster& cl = clusters[out];
    const auto& run = ws.runs[a];
    const float* h = hag.row_ptr(run.row);
    const float* top = dem.top->row_ptr(run.row);
    for (int c = run.c0; c <= run.c1; ++c) {
      const CellIndex cell{run.row, c};
      cl.cells.push_back(cell);
      const float ground = top[c] - h[c];
      float vals[3];
      const int nv = ground::CellPointValues(dem, run.row, c, vals);
      for (int k = 0; k < nv; ++k) {
        const float above = vals[k] - ground;
        if (above > thr) {
          cl.points.push_back({cell, above});
          cl.max_height = std::max(cl.max_height, above);
        }
      }
    }
  }
  return clusters;
}

absl::StatusOr<std::vector<Cluster>> ExtractClusters(const LayeredRaster& dem,
                                                     const Layer& height_above_ground,
                                                     const ClusterParams& params,
                                                     const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(ground::DemLayers layers, ground::ResolveDemLayers(dem));
  ClusterWorkspace ws;
  return ExtractClusters(layers, height_above_ground, params, ws, cancel);
}

}  // namespace digmap::segment
