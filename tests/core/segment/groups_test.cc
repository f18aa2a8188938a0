// Competing groupings: known groups of nearby clusters, their trees and the limits.
#include "core/segment/groups.h"

#include <vector>

#include "gtest/gtest.h"

namespace digmap::segment {
namespace {

constexpr double kCell = 0.25;

// A rectangle of cells with one point each, as ExtractClusters makes clusters.
Cluster Box(int r0, int c0, int rows, int cols, float h = 1.0f) {
  Cluster c;
  for (int r = r0; r < r0 + rows; ++r) {
    for (int col = c0; col < c0 + cols; ++col) {
      c.cells.push_back({r, col});
      c.points.push_back({{r, col}, h});
    }
  }
  c.max_height = h;
  return c;
}

std::vector<SubclusterTree> Leaves(const std::vector<Cluster>& clusters) {
  std::vector<SubclusterTree> trees;
  for (const Cluster& c : clusters) trees.push_back(BuildSubclusterTree(c, SubclusterParams()));
  return trees;
}

TEST(GroupsTest, ClustersWithinTheGapsFormANestedGroup) {
  // A and B 0.5 m apart (two empty cells), C 1.0 m beyond B, D 3 m away from all.
  std::vector<Cluster> clusters = {Box(10, 10, 4, 4), Box(10, 16, 4, 4), Box(10, 24, 4, 4),
                                   Box(30, 10, 4, 4)};
  std::vector<SubclusterTree> trees = Leaves(clusters);
  ASSERT_TRUE(GroupClusters(60, 60, kCell, GroupParams(), clusters, trees).ok());
  ASSERT_EQ(clusters.size(), 2u);
  ASSERT_EQ(trees.size(), 2u);
  // The group: root {A,B,C} -> [{A,B} -> [A, B], C], pre-order.
  const SubclusterTree& g = trees[0];
  EXPECT_EQ(clusters[0].cells.size(), 48u);
  EXPECT_EQ(clusters[0].points.size(), 48u);
  ASSERT_EQ(g.nodes.size(), 5u);
  EXPECT_EQ(g.nodes[0].cells.size(), 48u);
  ASSERT_EQ(g.nodes[0].children.size(), 2u);
  const SubclusterNode& ab = g.nodes[g.nodes[0].children[0]];
  EXPECT_EQ(ab.cells.size(), 32u);
  EXPECT_EQ(ab.parent, 0);
  ASSERT_EQ(ab.children.size(), 2u);
  EXPECT_EQ(g.nodes[ab.children[0]].cells.front(), (CellIndex{10, 10}));
  EXPECT_EQ(g.nodes[ab.children[1]].cells.front(), (CellIndex{10, 16}));
  EXPECT_EQ(g.nodes[g.nodes[0].children[1]].cells.front(), (CellIndex{10, 24}));
  // The lone cluster keeps its own tree.
  EXPECT_EQ(trees[1].nodes.size(), 1u);
  EXPECT_EQ(clusters[1].cells.front(), (CellIndex{30, 10}));
  // Merged cells are row-major and the points follow them.
  for (std::size_t k = 1; k < clusters[0].cells.size(); ++k) {
    const CellIndex a = clusters[0].cells[k - 1], b = clusters[0].cells[k];
    EXPECT_TRUE(a.row < b.row || (a.row == b.row && a.col < b.col));
    EXPECT_EQ(clusters[0].points[k].cell, b);
  }
}

TEST(GroupsTest, NoLevelsOrLargeGroupsLeaveTheClustersAlone) {
  std::vector<Cluster> clusters = {Box(10, 10, 4, 4), Box(10, 16, 4, 4)};
  std::vector<SubclusterTree> trees = Leaves(clusters);
  GroupParams none;
  none.gap_levels_m.clear();
  ASSERT_TRUE(GroupClusters(40, 40, kCell, none, clusters, trees).ok());
  EXPECT_EQ(clusters.size(), 2u);
  GroupParams small;
  small.max_group_cells = 20;  // the pair would have 32
  ASSERT_TRUE(GroupClusters(40, 40, kCell, small, clusters, trees).ok());
  EXPECT_EQ(clusters.size(), 2u);
  EXPECT_EQ(trees[0].nodes.size(), 1u);
  GroupParams bad;
  bad.gap_levels_m = {1.0, 0.5};
  EXPECT_EQ(GroupClusters(40, 40, kCell, bad, clusters, trees).code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace digmap::segment
