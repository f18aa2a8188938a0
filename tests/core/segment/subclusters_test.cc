// Competing subclusters: known splits, eq. (1) selection, fast tree == naive Alg. 1.
#include "core/segment/subclusters.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "gtest/gtest.h"

namespace digmap::segment {
namespace {

// ---- Naive reference of Alg. 1 (quadratic), same semantics as the header states. ----
class NaiveAlg1 {
 public:
  NaiveAlg1(const Cluster& cl, const SubclusterParams& p) : cl_(cl), p_(p) {
    for (std::size_t l = 0; l < cl.cells.size(); ++l)
      local_[{cl.cells[l].row, cl.cells[l].col}] = static_cast<int>(l);
    for (const ObjectPoint& pt : cl.points)
      point_cell_.push_back(local_.at({pt.cell.row, pt.cell.col}));
    neighbours_.resize(cl.cells.size());
    for (std::size_t l = 0; l < cl.cells.size(); ++l) {
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          auto it = local_.find({cl.cells[l].row + dr, cl.cells[l].col + dc});
          if ((dr | dc) != 0 && it != local_.end()) neighbours_[l].push_back(it->second);
        }
      }
    }
  }

  SubclusterTree Run() {
    std::vector<int> pts(cl_.points.size()), cells(cl_.cells.size());
    for (std::size_t k = 0; k < pts.size(); ++k) pts[k] = static_cast<int>(k);
    for (std::size_t k = 0; k < cells.size(); ++k) cells[k] = static_cast<int>(k);
    Subdivide(pts, cells, -1);
    return tree_;
  }

 private:
  void Subdivide(std::vector<int> pts, const std::vector<int>& cells, int parent) {
    const int idx = static_cast<int>(tree_.nodes.size());
    tree_.nodes.emplace_back();
    tree_.nodes.back().parent = parent;
    for (int l : cells) tree_.nodes.back().cells.push_back(cl_.cells[l]);
    if (parent >= 0) tree_.nodes[parent].children.push_back(idx);
    std::sort(pts.begin(), pts.end(), [&](int a, int b) {
      const float ha = cl_.points[a].height, hb = cl_.points[b].height;
      return ha < hb || (ha == hb && a < b);
    });
    std::size_t removed = 0;
    while (pts.size() - removed > static_cast<std::size_t>(p_.min_split_points)) {
      ++removed;  // delete the lowest point
      // Euclidean clustering of the remaining points on the grid, from scratch.
      std::vector<int> count(cl_.cells.size(), 0);  // local cell -> remaining points
      for (std::size_t k = removed; k < pts.size(); ++k) ++count[point_cell_[pts[k]]];
      std::vector<int> comp(cl_.cells.size(), -1);  // local cell -> component
      std::vector<int> comp_size;
      for (int cell : cells) {
        if (count[cell] == 0 || comp[cell] >= 0) continue;
        const int id = static_cast<int>(comp_size.size());
        comp_size.push_back(0);
        std::vector<int> queue = {cell};
        comp[cell] = id;
        while (!queue.empty()) {
          const int c = queue.back();
          queue.pop_back();
          comp_size[id] += count[c];
          for (int nb : neighbours_[c]) {
            if (count[nb] == 0 || comp[nb] >= 0) continue;
            comp[nb] = id;
            queue.push_back(nb);
          }
        }
      }
      int big = 0;
      for (int s : comp_size) big += s > p_.min_part_points ? 1 : 0;
      if (big < p_.min_parts) continue;
      // Parts ordered by their first cell in the node's (row-major) cell order.
      std::map<int, int> part_of_comp;
      std::map<int, int> part_of_cell;
      int num_parts = 0;
      for (int l : cells) {
        const int k = comp[l];
        if (k < 0 || comp_size[k] <= p_.min_part_points) continue;
        if (!part_of_comp.count(k)) part_of_comp[k] = num_parts++;
        part_of_cell[l] = part_of_comp[k];
      }
      std::map<int, int> assigned = part_of_cell;
      for (int l : cells) {
        if (part_of_cell.count(l)) continue;
        long best_d2 = std::numeric_limits<long>::max();
        int best_part = -1;
        for (const auto& [q, part] : part_of_cell) {
          const long dr = cl_.cells[q].row - cl_.cells[l].row;
          const long dc = cl_.cells[q].col - cl_.cells[l].col;
          const long d2 = dr * dr + dc * dc;
          if (d2 < best_d2 || (d2 == best_d2 && part < best_part)) {
            best_d2 = d2;
            best_part = part;
          }
        }
        assigned[l] = best_part;
      }
      std::vector<std::vector<int>> child_cells(num_parts), child_pts(num_parts);
      for (int l : cells) child_cells[assigned[l]].push_back(l);
      for (int pt : pts) child_pts[assigned[point_cell_[pt]]].push_back(pt);
      for (int j = 0; j < num_parts; ++j) Subdivide(child_pts[j], child_cells[j], idx);
      return;
    }
  }

  const Cluster& cl_;
  SubclusterParams p_;
  std::map<std::pair<int, int>, int> local_;
  std::vector<int> point_cell_;
  std::vector<std::vector<int>> neighbours_;  // 8-neighbours in the cluster, local ids
  SubclusterTree tree_;
};

// A cluster from a height function over cells (row-major), 1 point per cell plus extra
// lower points per cell from `extra(r, c)`.
Cluster MakeCluster(const std::vector<std::pair<CellIndex, std::vector<float>>>& cells) {
  Cluster cl;
  for (const auto& [cell, heights] : cells) {
    cl.cells.push_back(cell);
    for (float h : heights) {
      cl.points.push_back({cell, h});
      cl.max_height = std::max(cl.max_height, h);
    }
  }
  return cl;
}

void ExpectTreesEqual(const SubclusterTree& a, const SubclusterTree& b) {
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  for (std::size_t i = 0; i < a.nodes.size(); ++i) {
    EXPECT_EQ(a.nodes[i].parent, b.nodes[i].parent) << "node " << i;
    EXPECT_EQ(a.nodes[i].children, b.nodes[i].children) << "node " << i;
    EXPECT_EQ(a.nodes[i].cells, b.nodes[i].cells) << "node " << i;
  }
}

// Two boxes of different heights (2.0 m, 2.6 m) 10 x 8 cells each, side by side, joined by
// a seam column of 1.0 m (a low part between two touching vehicles).
Cluster TouchingBoxes() {
  std::vector<std::pair<CellIndex, std::vector<float>>> cells;
  for (int r = 0; r < 10; ++r) {
    for (int c = 0; c < 17; ++c) {
      const float h = c < 8 ? 2.0f : (c == 8 ? 1.0f : 2.6f);
      cells.push_back({{r, c}, {h}});
    }
  }
  return MakeCluster(cells);
}

TEST(SubclustersTest, ParamsValidate) {
  EXPECT_TRUE(SubclusterParams().Validate().ok());
  SubclusterParams p;
  p.min_parts = 1;
  EXPECT_FALSE(p.Validate().ok());
}

TEST(SubclustersTest, SplitsTwoTouchingBoxesOfDifferentHeights) {
  const Cluster cl = TouchingBoxes();
  const SubclusterTree tree = BuildSubclusterTree(cl, SubclusterParams());
  ASSERT_EQ(tree.nodes.size(), 3u);
  EXPECT_EQ(tree.nodes[0].cells.size(), 170u);
  ASSERT_EQ(tree.nodes[0].children, (std::vector<int>{1, 2}));
  const auto& a = tree.nodes[1].cells;
  const auto& b = tree.nodes[2].cells;
  EXPECT_EQ(a.size() + b.size(), 170u);
  // Box cells go to their own part; the seam (equidistant) to the first part.
  for (const CellIndex& c : a) EXPECT_LE(c.col, 8);
  for (const CellIndex& c : b) EXPECT_GE(c.col, 9);
  EXPECT_EQ(a.size(), 90u);
  EXPECT_EQ(b.size(), 80u);
  EXPECT_TRUE(tree.nodes[1].children.empty());
  EXPECT_TRUE(tree.nodes[2].children.empty());
  ExpectTreesEqual(tree, NaiveAlg1(cl, SubclusterParams()).Run());
}

TEST(SubclustersTest, SmallClusterIsALeaf) {
  std::vector<std::pair<CellIndex, std::vector<float>>> cells;
  for (int c = 0; c < 40; ++c) cells.push_back({{0, c}, {1.0f + 0.1f * (c % 3)}});
  const SubclusterTree tree = BuildSubclusterTree(MakeCluster(cells), SubclusterParams());
  ASSERT_EQ(tree.nodes.size(), 1u);
  EXPECT_EQ(tree.nodes[0].parent, -1);
  EXPECT_EQ(tree.nodes[0].cells.size(), 40u);
}

TEST(SubclustersTest, EmptyClusterGivesARoot) {
  const SubclusterTree tree = BuildSubclusterTree(Cluster(), SubclusterParams());
  ASSERT_EQ(tree.nodes.size(), 1u);
  EXPECT_TRUE(tree.nodes[0].cells.empty());
}

// Scorer: confident for a single box (80 or 90 cells), unsure for anything else.
ClusterScore BoxScorer(std::span<const CellIndex> cells) {
  if (cells.size() == 80 || cells.size() == 90) return {ObjectClass::kDumpTruck, 0.9f};
  return {ObjectClass::kSediment, 0.6f};
}

TEST(SubclustersTest, Eq1PrefersBetterChildren) {
  const SubclusterTree tree = BuildSubclusterTree(TouchingBoxes(), SubclusterParams());
  const Selection sel = SelectSubclusters(tree, BoxScorer, UnitClassWeights());
  EXPECT_EQ(sel.nodes, (std::vector<int>{1, 2}));
  ASSERT_EQ(sel.scores.size(), 2u);
  EXPECT_EQ(sel.scores[0].object_class, ObjectClass::kDumpTruck);
  EXPECT_FLOAT_EQ(sel.scores[1].confidence, 0.9f);
  // A class weight can turn it around: sediment x 2 beats dump trucks.
  ClassWeights w = UnitClassWeights();
  w[ToIndex(ObjectClass::kSediment)] = 2.0;
  const Selection sel2 = SelectSubclusters(tree, BoxScorer, w);
  EXPECT_EQ(sel2.nodes, (std::vector<int>{0}));
  EXPECT_EQ(sel2.scores[0].object_class, ObjectClass::kSediment);
  // Ties keep the parent.
  const Selection tie = SelectSubclusters(
      tree,
      [](std::span<const CellIndex>) {
        return ClusterScore{ObjectClass::kNoise, 0.5f};
      },
      UnitClassWeights());
  EXPECT_EQ(tie.nodes, (std::vector<int>{0}));
}

TEST(SubclustersTest, Eq1UsesMeanOfChildrenBestScores) {
  // Hand-built tree: 0 -> {1, 2}, 1 -> {3, 4}. Scores by first cell's column.
  SubclusterTree tree;
  tree.nodes.resize(5);
  for (int i = 0; i < 5; ++i) tree.nodes[i].cells = {{0, i}};
  tree.nodes[0].children = {1, 2};
  tree.nodes[1].children = {3, 4};
  tree.nodes[1].parent = tree.nodes[2].parent = 0;
  tree.nodes[3].parent = tree.nodes[4].parent = 1;
  const float conf[5] = {0.7f, 0.5f, 0.8f, 0.9f, 0.8f};
  auto scorer = [&](std::span<const CellIndex> cells) {
    return ClusterScore{ObjectClass::kBackhoe, conf[cells[0].col]};
  };
  // s~(1) = max(0.5, 0.85) = 0.85; s~(0) = max(0.7, (0.85 + 0.8) / 2 = 0.825) -> children.
  const Selection sel = SelectSubclusters(tree, scorer, UnitClassWeights());
  EXPECT_EQ(sel.nodes, (std::vector<int>{3, 4, 2}));
  EXPECT_EQ(SelectNoSubclusters(tree, scorer).nodes, (std::vector<int>{0}));
  EXPECT_EQ(SelectMaxSubclusters(tree, scorer).nodes, (std::vector<int>{2, 3, 4}));
}

// Random clusters: sums of a few bumps on a small grid, thresholded; 1-3 points per cell
// with heights quantized to 5 cm (ties on purpose).
Cluster RandomCluster(std::mt19937& rng, int size) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int bumps = 2 + static_cast<int>(u(rng) * 4);
  std::vector<std::array<double, 4>> b;
  for (int k = 0; k < bumps; ++k)
    b.push_back({u(rng) * size, u(rng) * size, 1.5 + 4.0 * u(rng), 0.8 + 2.5 * u(rng)});
  std::vector<std::vector<float>> top(size, std::vector<float>(size, 0.0f));
  for (int r = 0; r < size; ++r) {
    for (int c = 0; c < size; ++c) {
      double h = 0;
      for (const auto& bb : b) {
        const double d2 = (r - bb[0]) * (r - bb[0]) + (c - bb[1]) * (c - bb[1]);
        h = std::max(h, bb[3] * std::exp(-d2 / (2 * bb[2] * bb[2])));
      }
      h += 0.1 * u(rng);
      top[r][c] = static_cast<float>(std::round(h * 20.0) / 20.0);
    }
  }
  // Largest 8-connected component of cells above 0.5.
  std::vector<std::vector<int>> comp(size, std::vector<int>(size, -1));
  std::vector<int> sizes;
  for (int r = 0; r < size; ++r) {
    for (int c = 0; c < size; ++c) {
      if (top[r][c] <= 0.5f || comp[r][c] >= 0) continue;
      const int id = static_cast<int>(sizes.size());
      sizes.push_back(0);
      std::vector<std::pair<int, int>> q = {{r, c}};
      comp[r][c] = id;
      while (!q.empty()) {
        auto [rr, cc] = q.back();
        q.pop_back();
        ++sizes[id];
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            const int r2 = rr + dr, c2 = cc + dc;
            if (r2 < 0 || c2 < 0 || r2 >= size || c2 >= size) continue;
            if (top[r2][c2] <= 0.5f || comp[r2][c2] >= 0) continue;
            comp[r2][c2] = id;
            q.push_back({r2, c2});
          }
      }
    }
  }
  const int best = static_cast<int>(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
  std::vector<std::pair<CellIndex, std::vector<float>>> cells;
  for (int r = 0; r < size; ++r) {
    for (int c = 0; c < size; ++c) {
      if (comp[r][c] != best) continue;
      std::vector<float> hs = {top[r][c]};
      const int extra = (r % 2 == 0) ? static_cast<int>(u(rng) * 3) : 0;
      for (int k = 0; k < extra; ++k) {
        const float h =
            static_cast<float>(std::round((0.5 + (top[r][c] - 0.5) * u(rng)) * 20.0) / 20.0);
        if (h > 0.5f) hs.push_back(h);
      }
      cells.push_back({{r + 100, c + 50}, hs});
    }
  }
  return MakeCluster(cells);
}

TEST(SubclustersTest, FastTreeEqualsNaiveAlg1OnRandomClusters) {
  std::mt19937 rng(12345);
  int with_splits = 0, deep = 0, total = 0;
  const SubclusterParams paper;
  const SubclusterParams fine = [] {
    SubclusterParams p;
    p.min_split_points = 12;
    p.min_part_points = 5;
    return p;
  }();
  const SubclusterParams three = [] {
    SubclusterParams p;
    p.min_parts = 3;
    p.min_split_points = 20;
    p.min_part_points = 6;
    return p;
  }();
  SubclusterWorkspace ws;  // reused across clusters
  for (int trial = 0; trial < 100; ++trial) {
    const Cluster cl = RandomCluster(rng, 12 + trial % 12);
    for (const SubclusterParams* p : {&paper, &fine, &three}) {
      const SubclusterTree fast = BuildSubclusterTree(cl, *p, ws);
      const SubclusterTree naive = NaiveAlg1(cl, *p).Run();
      ExpectTreesEqual(fast, naive);
      if (::testing::Test::HasFailure()) {
        ADD_FAILURE() << "trial " << trial << " points " << cl.points.size();
        return;
      }
      ++total;
      with_splits += fast.nodes.size() > 1 ? 1 : 0;
      bool has_grandchild = false;
      for (const auto& n : fast.nodes) has_grandchild |= n.parent > 0;
      deep += has_grandchild ? 1 : 0;
    }
  }
  // The comparison is only meaningful when many trees do split, some recursively.
  EXPECT_GT(with_splits, total / 4) << with_splits << " of " << total;
  EXPECT_GT(deep, total / 20) << deep << " of " << total;
}

TEST(SubclustersTest, ChildrenPartitionParentCells) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Cluster cl = RandomCluster(rng, 30);
    SubclusterParams p;
    p.min_split_points = 12;
    p.min_part_points = 5;
    const SubclusterTree tree = BuildSubclusterTree(cl, p);
    EXPECT_EQ(tree.nodes[0].cells, cl.cells);
    for (const auto& node : tree.nodes) {
      if (node.children.empty()) continue;
      std::size_t sum = 0;
      for (int ch : node.children) sum += tree.nodes[ch].cells.size();
      EXPECT_EQ(sum, node.cells.size());
    }
  }
}

}  // namespace
}  // namespace digmap::segment
