// Competing subclusters: merge-tree construction of Alg. 1's tree and eq. (1) selection.
#include "core/segment/subclusters.h"

#include <algorithm>
#include <cstring>
#include <limits>

namespace digmap::segment {
namespace {

constexpr int kDr[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
constexpr int kDc[8] = {-1, 0, 1, -1, 1, -1, 0, 1};

struct Task {
  int parent = -1;
  std::vector<std::int32_t> cells;  // local cell ids, ascending (row-major)
  std::vector<std::int32_t> pts;    // point indices, ascending (height, index)
};

class TreeBuilder {
 public:
  TreeBuilder(const Cluster& cluster, const SubclusterParams& params, SubclusterWorkspace& ws)
      : cl_(cluster), params_(params), ws_(ws) {}

  SubclusterTree Build() {
    SubclusterTree tree;
    const std::int32_t m = static_cast<std::int32_t>(cl_.cells.size());
    if (m == 0) {
      tree.nodes.emplace_back();
      return tree;
    }
    SetUpLocalIndex();
    Task root;
    root.cells.resize(static_cast<std::size_t>(m));
    for (std::int32_t l = 0; l < m; ++l) root.cells[l] = l;
    // Sort by (height, index) on packed keys: order-preserving float bits, then the index.
    auto& keys = ws_.sort_keys;
    keys.resize(cl_.points.size());
    for (std::size_t k = 0; k < keys.size(); ++k) {
      std::uint32_t bits;
      const float h = cl_.points[k].height == 0.0f ? 0.0f : cl_.points[k].height;  // -0 == 0
      std::memcpy(&bits, &h, sizeof(bits));
      bits = (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);
      keys[k] = (static_cast<std::uint64_t>(bits) << 32) | static_cast<std::uint32_t>(k);
    }
    std::sort(keys.begin(), keys.end());
    root.pts.reserve(keys.size());
    for (std::size_t k = 0; k < keys.size(); ++k) {
      const std::int32_t pt = static_cast<std::int32_t>(keys[k] & 0xFFFFFFFFu);
      if (ws_.point_cell[pt] >= 0) root.pts.push_back(pt);  // a point off the cells: ignored
    }
    std::vector<Task> stack;
    stack.push_back(std::move(root));
    std::vector<Task> children;
    while (!stack.empty()) {
      Task task = std::move(stack.back());
      stack.pop_back();
      const int index = static_cast<int>(tree.nodes.size());
      tree.nodes.emplace_back();
      SubclusterNode& node = tree.nodes.back();
      node.parent = task.parent;
      node.cells.reserve(task.cells.size());
      for (std::int32_t l : task.cells) node.cells.push_back(cl_.cells[l]);
      if (task.parent >= 0) tree.nodes[task.parent].children.push_back(index);
      children.clear();
      Split(task, index, children);
      for (auto it = children.rbegin(); it != children.rend(); ++it)
        stack.push_back(std::move(*it));
    }
    return tree;
  }

 private:
  void SetUpLocalIndex() {
    int r0 = std::numeric_limits<int>::max(), c0 = r0, r1 = std::numeric_limits<int>::min(),
        c1 = r1;
    for (const CellIndex& c : cl_.cells) {
      r0 = std::min(r0, c.row);
      r1 = std::max(r1, c.row);
      c0 = std::min(c0, c.col);
      c1 = std::max(c1, c.col);
    }
    r0_ = r0;
    c0_ = c0;
    bh_ = r1 - r0 + 1;
    bw_ = c1 - c0 + 1;
    ws_.local_of_bbox.assign(static_cast<std::size_t>(bh_) * bw_, -1);
    const std::size_t m = cl_.cells.size();
    for (std::size_t l = 0; l < m; ++l)
      ws_.local_of_bbox[Bbox(cl_.cells[l].row, cl_.cells[l].col)] = static_cast<std::int32_t>(l);
    ws_.uf_parent.resize(m);
    ws_.uf_points.resize(m);
    ws_.stamp.assign(m, -1);
    ws_.part_of.assign(m, -1);
    ws_.node_mark.assign(m, -1);
    // Local cell of each point (points are grouped by cell in cells order).
    // 8-neighbours of every cell (local ids, -1 outside), in kDr / kDc order.
    ws_.neighbours.resize(8 * m);
    for (std::size_t l = 0; l < m; ++l) {
      for (int k = 0; k < 8; ++k)
        ws_.neighbours[8 * l + k] = Local(cl_.cells[l].row + kDr[k], cl_.cells[l].col + kDc[k]);
    }
    ws_.point_cell.resize(cl_.points.size());
    std::size_t l = 0;
    for (std::size_t k = 0; k < cl_.points.size(); ++k) {
      while (l < m && !(cl_.cells[l] == cl_.points[k].cell)) ++l;
      if (l == m) {  // not grouped as documented: fall back to a lookup
        l = 0;
        ws_.point_cell[k] = Local(cl_.points[k].cell.row, cl_.points[k].cell.col);
        continue;
      }
      ws_.point_cell[k] = static_cast<std::int32_t>(l);
    }
    pass_ = 0;
  }

  std::size_t Bbox(int r, int c) const {
    return static_cast<std::size_t>(r - r0_) * bw_ + static_cast<std::size_t>(c - c0_);
  }
  // Local id of (r, c), -1 outside the cluster.
  std::int32_t Local(int r, int c) const {
    if (r < r0_ || c < c0_ || r >= r0_ + bh_ || c >= c0_ + bw_) return -1;
    return ws_.local_of_bbox[Bbox(r, c)];
  }

  std::int32_t Find(std::int32_t i) {
    std::int32_t* p = ws_.uf_parent.data();
    while (p[i] != i) {
      p[i] = p[p[i]];
      i = p[i];
    }
    return i;
  }

  // Adds the top `t_max` points of `pts` in descending order; returns the largest t in
  // [min_split_points, t_max] after which >= min_parts components have > min_part_points
  // points (-1 if none). Leaves the union-find state of t_max points under pass_.
  int TopDown(const std::vector<std::int32_t>& pts, int t_max, bool record) {
    ++pass_;
    const int n = static_cast<int>(pts.size());
    const std::int32_t big_size = params_.min_part_points;
    std::int32_t* parent = ws_.uf_parent.data();
    std::int32_t* size = ws_.uf_points.data();
    std::int32_t* stamp = ws_.stamp.data();
    int big = 0, best = -1;
    for (int t = 1; t <= t_max; ++t) {
      const std::int32_t l = ws_.point_cell[pts[n - t]];
      std::int32_t root;
      if (stamp[l] != pass_) {
        stamp[l] = pass_;
        parent[l] = l;
        size[l] = 1;
        if (1 > big_size) ++big;
        root = l;
        const std::int32_t* nbr = ws_.neighbours.data() + 8 * static_cast<std::size_t>(l);
        for (int k = 0; k < 8; ++k) {
          const std::int32_t nl = nbr[k];
          if (nl < 0 || stamp[nl] != pass_) continue;
          std::int32_t other = Find(nl);
          if (other == root) continue;
          const std::int32_t sa = size[root], sb = size[other];
          big -= (sa > big_size) + (sb > big_size);
          big += (sa + sb > big_size);
          if (sa < sb) std::swap(root, other);
          parent[other] = root;
          size[root] = sa + sb;
        }
      } else {
        root = Find(l);
        const std::int32_t s = size[root];
        if (s == big_size) ++big;
        size[root] = s + 1;
      }
      if (record && t >= params_.min_split_points && big >= params_.min_parts) best = t;
    }
    return best;
  }

  // Every cell of the node without a part joins the part of the nearest boundary cell
  // (squared distance, ties: lower part). Boundary cells are bucketed (kBucket x kBucket
  // cells) and searched in rings of buckets until no closer or equally close cell can be
  // left, which keeps the result identical to a scan over all of them.
  void AssignToNearestPart(const Task& task, const std::vector<std::int32_t>& boundary) {
    constexpr int kBucket = 2;
    std::int32_t* part_of = ws_.part_of.data();
    int nr0 = std::numeric_limits<int>::max(), nc0 = nr0, nr1 = -1, nc1 = -1;
    for (std::int32_t l : task.cells) {
      const CellIndex c = cl_.cells[l];
      nr0 = std::min(nr0, c.row);
      nr1 = std::max(nr1, c.row);
      nc0 = std::min(nc0, c.col);
      nc1 = std::max(nc1, c.col);
    }
    const int nbr = (nr1 - nr0) / kBucket + 1, nbc = (nc1 - nc0) / kBucket + 1;
    auto& start = ws_.bucket_start;
    auto& items = ws_.bucket_items;
    start.assign(static_cast<std::size_t>(nbr) * nbc + 1, 0);
    auto bucket_of = [&](const CellIndex& c) {
      return static_cast<std::size_t>((c.row - nr0) / kBucket) * nbc + (c.col - nc0) / kBucket;
    };
    for (std::int32_t b : boundary) ++start[bucket_of(cl_.cells[b]) + 1];
    for (std::size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
    items.resize(boundary.size());
    {
      ws_.bucket_fill.assign(start.begin(), start.end() - 1);
      for (std::int32_t b : boundary) {
        const CellIndex c = cl_.cells[b];
        items[ws_.bucket_fill[bucket_of(c)]++] = {c.row, c.col, part_of[b]};
      }
    }
    for (std::int32_t l : task.cells) {
      if (part_of[l] >= 0) continue;
      const CellIndex c = cl_.cells[l];
      const int br = (c.row - nr0) / kBucket, bc = (c.col - nc0) / kBucket;
      std::int64_t best_d2 = std::numeric_limits<std::int64_t>::max();
      std::int32_t best_part = -1;
      const int max_ring = std::max(std::max(br, nbr - 1 - br), std::max(bc, nbc - 1 - bc));
      for (int k = 0; k <= max_ring; ++k) {
        if (k > 0) {
          const std::int64_t lo = static_cast<std::int64_t>(k - 1) * kBucket + 1;
          if (best_d2 < lo * lo) break;
        }
        for (int rr = std::max(0, br - k); rr <= std::min(nbr - 1, br + k); ++rr) {
          const bool edge_row = rr == br - k || rr == br + k;
          const int step = edge_row ? 1 : 2 * k;
          for (int cc = bc - k; cc <= bc + k; cc += (step == 0 ? 1 : step)) {
            if (cc < 0 || cc >= nbc) continue;
            const std::size_t bi = static_cast<std::size_t>(rr) * nbc + cc;
            for (std::int32_t e = start[bi]; e < start[bi + 1]; ++e) {
              const auto& it = items[e];
              const std::int64_t dr = it.row - c.row, dc = it.col - c.col;
              const std::int64_t d2 = dr * dr + dc * dc;
              if (d2 < best_d2 || (d2 == best_d2 && it.part < best_part)) {
                best_d2 = d2;
                best_part = it.part;
              }
            }
          }
        }
      }
      part_of[l] = best_part;
    }
  }

  void Split(const Task& task, int index, std::vector<Task>& children) {
    const int n = static_cast<int>(task.pts.size());
    if (n <= params_.min_split_points) return;
    const int best = TopDown(task.pts, n - 1, /*record=*/true);
    if (best < 0) return;
    TopDown(task.pts, best, /*record=*/false);
    const std::int32_t node_mark = pass_;
    std::int32_t* part_of = ws_.part_of.data();
    std::int32_t* mark = ws_.node_mark.data();
    for (std::int32_t l : task.cells) {
      part_of[l] = -1;
      mark[l] = node_mark;
    }
    int num_parts = 0;
    for (std::int32_t l : task.cells) {
      if (ws_.stamp[l] != pass_) continue;
      const std::int32_t r = Find(l);
      if (ws_.uf_points[r] <= params_.min_part_points) continue;
      if (part_of[r] < 0) part_of[r] = num_parts++;
      part_of[l] = part_of[r];
    }
    // Boundary cells of the parts (a 4-neighbour outside the part): the nearest cell of a
    // part to any outside cell is one of them, ties included.
    auto same_part = [&](std::int32_t nl, std::int32_t part) {
      return nl >= 0 && mark[nl] == node_mark && part_of[nl] == part;
    };
    std::vector<std::int32_t>& boundary = ws_.boundary;
    boundary.clear();
    for (std::int32_t l : task.cells) {
      const std::int32_t part = part_of[l];
      if (part < 0) continue;
      const std::int32_t* nbr = ws_.neighbours.data() + 8 * static_cast<std::size_t>(l);
      for (int k : {1, 3, 4, 6}) {  // the 4-neighbours in kDr / kDc order
        if (!same_part(nbr[k], part)) {
          boundary.push_back(l);
          break;
        }
      }
    }
    AssignToNearestPart(task, boundary);
    children.resize(static_cast<std::size_t>(num_parts));
    for (Task& ch : children) {
      ch.parent = index;
      ch.cells.clear();
      ch.pts.clear();
    }
    for (std::int32_t l : task.cells) children[part_of[l]].cells.push_back(l);
    for (std::int32_t pt : task.pts) children[part_of[ws_.point_cell[pt]]].pts.push_back(pt);
  }

  const Cluster& cl_;
  const SubclusterParams& params_;
  SubclusterWorkspace& ws_;
  int r0_ = 0, c0_ = 0, bh_ = 0, bw_ = 0;
  std::int32_t pass_ = 0;
};

double Weighted(const ClusterScore& s, const ClassWeights& w) {
  return w[ToIndex(s.object_class)] * static_cast<double>(s.confidence);
}

}  // namespace

absl::Status SubclusterParams::Validate() const {
  if (min_part_points < 0) return absl::InvalidArgumentError("min_part_points must be >= 0");
  if (min_split_points < 1) return absl::InvalidArgumentError("min_split_points must be >= 1");
  if (min_parts < 2) return absl::InvalidArgumentError("min_parts must be >= 2");
  return absl::OkStatus();
}

SubclusterTree BuildSubclusterTree(const Cluster& cluster, const SubclusterParams& params) {
  SubclusterWorkspace ws;
  return BuildSubclusterTree(cluster, params, ws);
}

SubclusterTree BuildSubclusterTree(const Cluster& cluster, const SubclusterParams& params,
                                   SubclusterWorkspace& workspace) {
  TreeBuilder builder(cluster, params, workspace);
  return builder.Build();
}

Selection SelectSubclusters(const SubclusterTree& tree, const ClusterScorer& scorer,
                            const ClassWeights& weights) {
  Selection sel;
  const int n = static_cast<int>(tree.nodes.size());
  if (n == 0) return sel;
  std::vector<ClusterScore> raw(static_cast<std::size_t>(n));
  std::vector<double> best(static_cast<std::size_t>(n));
  std::vector<char> use_children(static_cast<std::size_t>(n), 0);
  // Pre-order: children have larger indices than their parent.
  for (int i = n - 1; i >= 0; --i) {
    const SubclusterNode& node = tree.nodes[i];
    raw[i] = scorer(node.cells);
    const double s = Weighted(raw[i], weights);
    best[i] = s;
    if (!node.children.empty()) {
      double sum = 0;
      for (int ch : node.children) sum += best[ch];
      const double mean = sum / static_cast<double>(node.children.size());
      if (mean > s) {
        best[i] = mean;
        use_children[i] = 1;
      }
    }
  }
  std::vector<int> stack = {0};
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    if (use_children[i]) {
      const auto& ch = tree.nodes[i].children;
      for (auto it = ch.rbegin(); it != ch.rend(); ++it) stack.push_back(*it);
    } else {
      sel.nodes.push_back(i);
      sel.scores.push_back(raw[i]);
    }
  }
  return sel;
}

Selection SelectNoSubclusters(const SubclusterTree& tree, const ClusterScorer& scorer) {
  Selection sel;
  if (tree.nodes.empty()) return sel;
  sel.nodes.push_back(0);
  sel.scores.push_back(scorer(tree.nodes[0].cells));
  return sel;
}

Selection SelectMaxSubclusters(const SubclusterTree& tree, const ClusterScorer& scorer) {
  Selection sel;
  for (int i = 0; i < static_cast<int>(tree.nodes.size()); ++i) {
    if (!tree.nodes[i].children.empty()) continue;
    sel.nodes.push_back(i);
    sel.scores.push_back(scorer(tree.nodes[i].cells));
  }
  return sel;
}

}  // namespace digmap::segment
