// Per-category uniform-grid index over a node map, for annulus queries.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/reloc/semantic_map.h"

namespace digmap::reloc {

// An immutable node map with one uniform grid per category (cells in a flat CSR layout:
// per cell the start of its nodes in one array). Shared read-only by many trackers;
// thread-safe for concurrent reads.
class RelocMap {
 public:
  // INVALID_ARGUMENT for a non-finite node position. The cell size of each category's grid
  // is about one node per cell (at least 1 m; at most 4096 cells per side).
  [[nodiscard]] static absl::StatusOr<std::shared_ptr<const RelocMap>> Create(NodeMap map);

  [[nodiscard]] const NodeMap& map() const { return map_; }
  [[nodiscard]] const std::vector<EnvironmentNode>& nodes() const { return map_.nodes(); }
  [[nodiscard]] int num_categories() const { return static_cast<int>(grids_.size()); }
  // Indices of the nodes of `category`, in map order.
  [[nodiscard]] const std::vector<int>& NodesOf(CategoryId category) const {
    return grids_[category].members;
  }

  // Calls f(node_index, dx, dy, d2) for every node of `category` whose distance d to
  // (cx, cy) satisfies r_min <= d <= r_max (dx, dy = node - centre). Order: by cell
  // (row-major), then map order within a cell: deterministic. Returns the number of nodes
  // examined (those in the cells the annulus' bounding box touches).
  template <typename F>
  std::int64_t ForEachInAnnulus(CategoryId category, double cx, double cy, double r_min,
                                double r_max, F&& f) const;

 private:
  struct Grid {
    std::vector<int> members;  // map order
    double x0 = 0.0, y0 = 0.0, cell = 1.0, inv_cell = 1.0;
    int nx = 0, ny = 0;
    std::vector<int> cell_start;  // nx * ny + 1
    std::vector<int> ids;         // node indices grouped by cell
    std::vector<double> xs, ys;   // their positions
  };
  RelocMap() = default;
  NodeMap map_;
  std::vector<Grid> grids_;
};

template <typename F>
std::int64_t RelocMap::ForEachInAnnulus(CategoryId category, double cx, double cy, double r_min,
                                        double r_max, F&& f) const {
  if (category >= grids_.size() || r_max < 0.0) return 0;
  const Grid& g = grids_[category];
  if (g.ids.empty()) return 0;
  std::int64_t examined = 0;
  auto cell_of = [](double v, int n) {  // clamped in double: no overflow far outside
    return static_cast<int>(std::clamp(std::floor(v), -1.0, static_cast<double>(n)));
  };
  const int c0 = std::max(0, cell_of((cx - r_max - g.x0) * g.inv_cell, g.nx));
  const int c1 = std::min(g.nx - 1, cell_of((cx + r_max - g.x0) * g.inv_cell, g.nx));
  const int r0 = std::max(0, cell_of((cy - r_max - g.y0) * g.inv_cell, g.ny));
  const int r1 = std::min(g.ny - 1, cell_of((cy + r_max - g.y0) * g.inv_cell, g.ny));
  const double lo2 = r_min > 0.0 ? r_min * r_min : 0.0;
  const double hi2 = r_max * r_max;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      const int cell = r * g.nx + c;
      examined += g.cell_start[cell + 1] - g.cell_start[cell];
      for (int k = g.cell_start[cell]; k < g.cell_start[cell + 1]; ++k) {
        const double dx = g.xs[k] - cx, dy = g.ys[k] - cy;
        const double d2 = dx * dx + dy * dy;
        if (d2 >= lo2 && d2 <= hi2) f(g.ids[k], dx, dy, d2);
      }
    }
  }
  return examined;
}

}  // namespace digmap::reloc
