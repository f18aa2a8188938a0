// Competing groupings of nearby clusters.
#include "core/segment/groups.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "core/ground/union_find.h"

namespace digmap::segment {
namespace {

bool CellLess(const CellIndex& a, const CellIndex& b) {
  return a.row != b.row ? a.row < b.row : a.col < b.col;
}

// The members' cells (row-major) and their points regrouped in that order.
Cluster MergeClusters(const std::vector<Cluster>& clusters, const std::vector<int>& members) {
  struct Span {
    CellIndex cell;
    const ObjectPoint* first;
    int count;
  };
  std::vector<Span> spans;
  Cluster out;
  for (int m : members) {
    const Cluster& c = clusters[m];
    std::size_t p = 0;
    for (const CellIndex& cell : c.cells) {
      const std::size_t start = p;
      while (p < c.points.size() && c.points[p].cell == cell) ++p;
      spans.push_back({cell, c.points.data() + start, static_cast<int>(p - start)});
    }
    out.max_height = std::max(out.max_height, c.max_height);
  }
  std::sort(spans.begin(), spans.end(),
            [](const Span& a, const Span& b) { return CellLess(a.cell, b.cell); });
  for (const Span& s : spans) {
    out.cells.push_back(s.cell);
    out.points.insert(out.points.end(), s.first, s.first + s.count);
  }
  return out;
}

}  // namespace

absl::Status GroupParams::Validate() const {
  double prev = 0.0;
  for (double g : gap_levels_m) {
    if (!(g > prev) || !std::isfinite(g) || g > 10.0) {
      return absl::InvalidArgumentError(
          "GroupParams.gap_levels_m must be ascending, positive and at most 10 m");
    }
    prev = g;
  }
  if (max_group_clusters < 2 || max_group_cells < 1) {
    return absl::InvalidArgumentError("GroupParams: max_group_clusters >= 2, max_group_cells >= 1");
  }
  return absl::OkStatus();
}

absl::Status GroupClusters(int rows, int cols, double cell_size, const GroupParams& params,
                           std::vector<Cluster>& clusters, std::vector<SubclusterTree>& trees) {
  if (absl::Status st = params.Validate(); !st.ok()) return st;
  if (clusters.size() != trees.size()) {
    return absl::InvalidArgumentError("GroupClusters: one tree per cluster expected");
  }
  if (!(cell_size > 0.0) || rows < 0 || cols < 0) {
    return absl::InvalidArgumentError("GroupClusters: bad grid");
  }
  const int n = static_cast<int>(clusters.size());
  if (params.gap_levels_m.empty() || n < 2) return absl::OkStatus();

  // Cluster id per grid cell (only the clusters' cells are touched).
  std::vector<std::int32_t> label(static_cast<std::size_t>(rows) * cols, -1);
  for (int i = 0; i < n; ++i) {
    for (const CellIndex& c : clusters[i].cells) {
      if (c.row < 0 || c.row >= rows || c.col < 0 || c.col >= cols) {
        return absl::InvalidArgumentError("GroupClusters: a cell lies outside the grid");
      }
      label[static_cast<std::size_t>(c.row) * cols + c.col] = i;
    }
  }
  std::vector<std::int64_t> cells_of(n);
  for (int i = 0; i < n; ++i) cells_of[i] = static_cast<std::int64_t>(clusters[i].cells.size());

  // Level by level: group id (a representative cluster) of every cluster.
  const int levels = static_cast<int>(params.gap_levels_m.size());
  std::vector<std::vector<std::int32_t>> group_of(levels + 1, std::vector<std::int32_t>(n));
  std::iota(group_of[0].begin(), group_of[0].end(), 0);
  for (int l = 1; l <= levels; ++l) {
    const int reach =
        static_cast<int>(std::floor(params.gap_levels_m[l - 1] / cell_size + 1e-9)) + 1;
    // Union-find over clusters (roots are the smallest index): the previous level's groups,
    // then every pair of clusters within this level's gap.
    std::vector<std::int32_t> uf(n, -1);
    for (int i = 0; i < n; ++i) {
      if (group_of[l - 1][i] != i) ground::internal::Union(uf.data(), i, group_of[l - 1][i]);
    }
    for (int i = 0; i < n; ++i) {
      for (const CellIndex& c : clusters[i].cells) {
        for (int dr = 0; dr <= reach; ++dr) {
          const int r = c.row + dr;
          if (r >= rows) break;
          for (int dc = -reach; dc <= reach; ++dc) {
            if (dr == 0 && dc <= 0) continue;
            const int cc = c.col + dc;
            if (cc < 0 || cc >= cols) continue;
            const std::int32_t j = label[static_cast<std::size_t>(r) * cols + cc];
            if (j >= 0 && j != i) ground::internal::Union(uf.data(), i, j);
          }
        }
      }
    }
    // Groups over the limits stay at the previous level's partition.
    std::vector<std::int64_t> g_cells(n, 0);
    std::vector<int> g_count(n, 0);
    for (int i = 0; i < n; ++i) {
      const std::int32_t root = ground::internal::Find(uf.data(), i);
      g_cells[root] += cells_of[i];
      ++g_count[root];
    }
    for (int i = 0; i < n; ++i) {
      const std::int32_t root = ground::internal::Find(uf.data(), i);
      const bool too_big =
          g_count[root] > params.max_group_clusters || g_cells[root] > params.max_group_cells;
      group_of[l][i] = too_big ? group_of[l - 1][i] : root;
    }
  }

  // Members of each group at each level.
  std::vector<Cluster> out_clusters;
  std::vector<SubclusterTree> out_trees;
  std::vector<char> done(n, 0);
  // Appends the subtree of the level-l group `g` (its member clusters `members`) to `tree`;
  // returns its node index.
  auto build = [&](auto&& self, int l, const std::vector<int>& members,
                   SubclusterTree& tree, int parent) -> int {
    if (l == 0) {
      const SubclusterTree& t = trees[members[0]];
      const int offset = static_cast<int>(tree.nodes.size());
      for (const SubclusterNode& node : t.nodes) {
        SubclusterNode copy = node;
        copy.parent = node.parent < 0 ? parent : node.parent + offset;
        for (int& ch : copy.children) ch += offset;
        tree.nodes.push_back(std::move(copy));
      }
      return offset;
    }
    // Distinct level-(l-1) groups among the members, ordered by their first cell.
    std::vector<std::vector<int>> parts;
    std::vector<std::int32_t> ids;
    for (int m : members) {
      const std::int32_t id = group_of[l - 1][m];
      auto it = std::find(ids.begin(), ids.end(), id);
      if (it == ids.end()) {
        ids.push_back(id);
        parts.push_back({m});
      } else {
        parts[static_cast<std::size_t>(it - ids.begin())].push_back(m);
      }
    }
    if (parts.size() == 1) return self(self, l - 1, parts[0], tree, parent);
    auto first_cell = [&](const std::vector<int>& ms) {
      CellIndex best = clusters[ms[0]].cells.front();
      for (int m : ms) {
        if (CellLess(clusters[m].cells.front(), best)) best = clusters[m].cells.front();
      }
      return best;
    };
    std::sort(parts.begin(), parts.end(), [&](const auto& a, const auto& b) {
      return CellLess(first_cell(a), first_cell(b));
    });
    const int me = static_cast<int>(tree.nodes.size());
    tree.nodes.emplace_back();
    tree.nodes[me].parent = parent;
    tree.nodes[me].cells = MergeClusters(clusters, members).cells;
    for (const std::vector<int>& part : parts) {
      const int child = self(self, l - 1, part, tree, me);
      tree.nodes[me].children.push_back(child);
    }
    return me;
  };
  for (int i = 0; i < n; ++i) {
    if (done[i]) continue;
    const std::int32_t top = group_of[levels][i];
    std::vector<int> members;
    for (int j = i; j < n; ++j) {
      if (group_of[levels][j] == top) members.push_back(j);
    }
    for (int m : members) done[m] = 1;
    if (members.size() == 1) {
      out_clusters.push_back(std::move(clusters[i]));
      out_trees.push_back(std::move(trees[i]));
      continue;
    }
    SubclusterTree tree;
    (void)build(build, levels, members, tree, -1);
    out_clusters.push_back(MergeClusters(clusters, members));
    out_trees.push_back(std::move(tree));
  }
  // Groups ordered by their first cell (clusters came in row-major order of first cells).
  std::vector<std::size_t> order(out_clusters.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return CellLess(out_clusters[a].cells.front(), out_clusters[b].cells.front());
  });
  clusters.clear();
  trees.clear();
  for (std::size_t k : order) {
    clusters.push_back(std::move(out_clusters[k]));
    trees.push_back(std::move(out_trees[k]));
  }
  return absl::OkStatus();
}

}  // namespace digmap::segment
