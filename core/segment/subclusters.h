// Competing subclusters (paper III-C, Alg. 1) as a tree, and their scoring by eq. (1).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "core/common/object_class.h"
#include "core/grid/site_grid.h"
#include "core/segment/clusters.h"

namespace digmap::segment {

struct SubclusterParams {
  int min_split_points = 40;  // a node with more points than this is split further (Alg. 1)
  int min_part_points = 20;   // a part of a split must have more points than this (Alg. 1)
  int min_parts = 2;          // a split needs at least this many parts ("more than one")

  // INVALID_ARGUMENT naming the first bad field.
  [[nodiscard]] absl::Status Validate() const;
};

// What the classifier says about a set of cells.
struct ClusterScore {
  ObjectClass object_class = ObjectClass::kNoise;
  float confidence = 0.0f;
};
using ClusterScorer = std::function<ClusterScore(std::span<const CellIndex> cells)>;
using ClassWeights = std::array<double, kNumObjectClasses>;  // all 1.0 = unweighted

[[nodiscard]] inline ClassWeights UnitClassWeights() {
  ClassWeights w;
  w.fill(1.0);
  return w;
}

struct SubclusterNode {
  std::vector<CellIndex> cells;  // row-major order; a node's children partition its cells
  int parent = -1;
  std::vector<int> children;
};

// nodes[0] is the root = the whole cluster; nodes are in depth-first pre-order (a child's
// subtree comes before its next sibling), children ordered by their first cell (row-major).
struct SubclusterTree {
  std::vector<SubclusterNode> nodes;
};

// Reusable buffers for BuildSubclusterTree. Not thread-safe.
struct SubclusterWorkspace {
  std::vector<std::int32_t> local_of_bbox;  // bounding-box cell -> local cell id, -1 outside
  std::vector<std::int32_t> uf_parent;
  std::vector<std::int32_t> uf_points;
  std::vector<std::int32_t> stamp;
  std::vector<std::int32_t> part_of;
  std::vector<std::int32_t> node_mark;
  std::vector<std::int32_t> point_cell;
  std::vector<std::int32_t> boundary;
  struct BoundaryCell {
    std::int32_t row = 0;
    std::int32_t col = 0;
    std::int32_t part = 0;
  };
  std::vector<std::int32_t> bucket_start;
  std::vector<std::int32_t> bucket_fill;
  std::vector<BoundaryCell> bucket_items;
  std::vector<std::uint64_t> sort_keys;
  std::vector<std::int32_t> neighbours;  // 8 per cell
};

// Alg. 1. Semantics (shared with the reference implementation in the tests):
// - Points are removed lowest first (ties: lower index in cluster.points first). After each
//   removal, while the node had more than min_split_points points, the remaining points are
//   clustered: a cell is present while it keeps a point; present cells are 8-connected. When
//   at least min_parts clusters have more than min_part_points points, they are the parts;
//   every other cell of the node (removed or in a small cluster) joins the part with the
//   nearest cell (Euclidean distance between cell centres; ties: the part that comes first).
//   Each part (with all its cells' points) becomes a child and is split the same way.
// - Implemented as a merge tree: per node, a top-down union-find pass over its
//   height-sorted points (one sort per cluster) finds the largest remainder that splits and
//   a second pass rebuilds the parts there; the nearest part is found through buckets of
//   boundary cells. A node costs O(n alpha(n)) plus the assignment, a tree O(n x depth),
//   never the naive O(n^2) re-clustering per removed point.
// Cells of the tree are the cluster's cells; a cluster with no points is a single root;
// points whose cell is not among the cluster's cells are ignored.
[[nodiscard]] SubclusterTree BuildSubclusterTree(const Cluster& cluster,
                                                 const SubclusterParams& params);
[[nodiscard]] SubclusterTree BuildSubclusterTree(const Cluster& cluster,
                                                 const SubclusterParams& params,
                                                 SubclusterWorkspace& workspace);

// The chosen nodes and the scorer's answer for each (parallel vectors).
struct Selection {
  std::vector<int> nodes;
  std::vector<ClusterScore> scores;
};

// Eq. (1) bottom-up: s(t) = weights[class] * confidence; s~(t) = max(s(t), mean of the
// children's s~); a node's children replace it only when their mean is strictly larger.
// Calls `scorer` once per node. Returns the selected nodes in pre-order.
[[nodiscard]] Selection SelectSubclusters(const SubclusterTree& tree, const ClusterScorer& scorer,
                                          const ClassWeights& weights);

// Baseline No-SC: the root only.
[[nodiscard]] Selection SelectNoSubclusters(const SubclusterTree& tree,
                                            const ClusterScorer& scorer);

// Baseline Max-SC: all leaves.
[[nodiscard]] Selection SelectMaxSubclusters(const SubclusterTree& tree,
                                             const ClusterScorer& scorer);

}  // namespace digmap::segment
