// Competing groupings above the clusters: 8-connected clusters that come within a small gap
// of each other are candidate parts of one object (a digmap extension of paper III-C).
//
// One object often reaches the grid as several 8-connected clusters: a row of pallet stacks
// or bulk bags with a hand's width between them, a truck's cab and bed, an excavator's boom
// behind a cell without returns (sparse or occluded LiDAR). The paper's competing subclusters
// only split a cluster (by deleting its lowest points); they never join two. Here clusters
// within gap_levels_m of each other are joined level by level into a group, and the group
// becomes the root of a tree whose children are the lower level's groups or the clusters'
// own subcluster trees. Eq. (1) then chooses between the group and its parts with the
// classifier's scores, as it chooses between a cluster and its subclusters: two cars parked
// 0.5 m apart score higher apart, a row of pallet stacks higher together.
#pragma once

#include <vector>

#include "absl/status/status.h"
#include "core/segment/clusters.h"
#include "core/segment/subclusters.h"

namespace digmap::segment {

struct GroupParams {
  // Gap levels [m], ascending: clusters whose cells come within a level's gap (Chebyshev
  // distance between cell centres minus one cell, i.e. the width of the gap between them)
  // join at that level. Empty = no grouping (the paper).
  std::vector<double> gap_levels_m = {0.5, 1.0};
  int max_group_clusters = 24;       // a larger group is not formed at that level
  std::int64_t max_group_cells = 8000;  // nor one with more cells (e.g. a whole dense yard)

  [[nodiscard]] absl::Status Validate() const;
};

// Replaces `clusters` and `trees` (parallel, one tree per cluster, as BuildSubclusterTree
// makes them) by their groups: a group's Cluster holds its members' cells (row-major) and
// points; its tree's root is the group, in depth-first pre-order with the member trees
// below. Clusters in no group keep their tree. Groups are ordered by their first cell.
// INVALID_ARGUMENT for bad params or sizes (rows x cols is the grid the cells lie on).
[[nodiscard]] absl::Status GroupClusters(int rows, int cols, double cell_size,
                                         const GroupParams& params,
                                         std::vector<Cluster>& clusters,
                                         std::vector<SubclusterTree>& trees);

}  // namespace digmap::segment
