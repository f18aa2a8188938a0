// Tests of node-map building: merging per category, centroids, road nodes.
#include "core/reloc/semantic_map.h"

#include "gtest/gtest.h"

namespace digmap::reloc {
namespace {

TEST(NodeMapTest, CategoryTableInternsInOrder) {
  NodeMap m;
  EXPECT_EQ(*m.InternCategory("dump_truck"), 0);
  EXPECT_EQ(*m.InternCategory("site_office"), 1);
  EXPECT_EQ(*m.InternCategory("dump_truck"), 0);
  EXPECT_EQ(m.FindCategory("site_office"), CategoryId{1});
  EXPECT_FALSE(m.FindCategory("toilet").has_value());
  EXPECT_FALSE(m.InternCategory("bad name").ok());
  EXPECT_FALSE(m.InternCategory("a,b").ok());
  EXPECT_FALSE(m.InternCategory("").ok());
  EXPECT_FALSE(m.AddNode("pole", {NAN, 0}).ok());
}

TEST(BuildNodeMapTest, MergesSameCategoryWithinRadiusToMidpoint) {
  const std::vector<Landmark> lm = {{"pole", {0, 0}},
                                    {"pole", {10, 0}},
                                    {"toilet", {5, 0}},
                                    {"pole", {50, 0}},
                                    {"pole", {69, 0}}};
  auto b = BuildNodeMap({}, lm);
  ASSERT_TRUE(b.ok());
  const auto& n = b->map.nodes();
  ASSERT_EQ(n.size(), 3u);
  EXPECT_EQ(n[0].position, (WorldPoint{5, 0}));  // the two poles' midpoint
  EXPECT_EQ(b->map.CategoryName(n[1].category), "toilet");
  EXPECT_EQ(n[2].position, (WorldPoint{59.5, 0}));
  EXPECT_EQ(b->source_to_node, (std::vector<int>{0, 0, 1, 2, 2}));
}

TEST(BuildNodeMapTest, CascadesWhenAMidpointComesNearAnotherNode) {
  // 0 and 25 stay apart; 12 merges into 0 (nearer: 12 < 13) giving 6, which is 19 m from 25:
  // those two merge into the lower index at 15.5.
  auto b = BuildNodeMap({}, {{"pole", {0, 0}}, {"pole", {25, 0}}, {"pole", {12, 0}}});
  ASSERT_TRUE(b.ok());
  ASSERT_EQ(b->map.size(), 1u);
  EXPECT_EQ(b->map.nodes()[0].position, (WorldPoint{15.5, 0}));
  EXPECT_EQ(b->source_to_node, (std::vector<int>{0, 0, 0}));
}

TEST(BuildNodeMapTest, RegionsUseCentroidOrPolygonCentroid) {
  std::vector<SemanticRegion> regions(2);
  regions[0].category = "dump_truck";
  regions[0].polygon = {{381000, 3951000}, {381010, 3951000}, {381010, 3951020}, {381000, 3951020}};
  regions[1].category = "sediment";
  regions[1].centroid = WorldPoint{381100, 3951100};
  auto b = BuildNodeMap(regions, {{"site_office", {381200, 3951000}}});
  ASSERT_TRUE(b.ok());
  ASSERT_EQ(b->map.size(), 3u);
  EXPECT_NEAR(b->map.nodes()[0].position.x, 381005.0, 1e-9);
  EXPECT_NEAR(b->map.nodes()[0].position.y, 3951010.0, 1e-9);
  EXPECT_EQ(b->map.nodes()[1].position, (WorldPoint{381100, 3951100}));
  EXPECT_EQ(b->map.CategoryName(2), "site_office");
  regions.push_back({"sediment", {}, std::nullopt});
  EXPECT_EQ(BuildNodeMap(regions, {}).status().code(), absl::StatusCode::kInvalidArgument);
  NodeMapParams bad;
  bad.merge_radius_m = -1;
  EXPECT_FALSE(BuildNodeMap({}, {}, bad).ok());
}

TEST(BuildNodeMapTest, ZeroRadiusKeepsEveryNode) {
  NodeMapParams p;
  p.merge_radius_m = 0.0;
  auto b = BuildNodeMap({}, {{"pole", {0, 0}}, {"pole", {0, 0}}}, p);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->map.size(), 2u);
}

TEST(RoadNodesTest, NewNodeOnSideChangeAndSpacing) {
  NodeMap m;
  ASSERT_TRUE(m.AddNode("pole", {10, 5}).ok());
  ASSERT_TRUE(m.AddNode("pole", {60, 5}).ok());
  ASSERT_TRUE(m.AddNode("toilet", {30, -5}).ok());
  std::vector<TraversalPose> drive;
  for (int x = 0; x <= 100; ++x) drive.push_back({{double(x), 0.0}, 0.0});
  RoadNodeParams p;
  p.max_range_m = 200;
  auto road = BuildRoadNodes(m, drive, p);
  ASSERT_TRUE(road.ok());
  // Spacing 20 m: 0, 21; the nearest left pole switches at x = 36 (35 is a tie); 57, 78, 99.
  std::vector<int> idx;
  for (const RoadNode& r : *road) idx.push_back(r.pose_index);
  EXPECT_EQ(idx, (std::vector<int>{0, 21, 36, 57, 78, 99}));
  EXPECT_EQ((*road)[0].left_node, 0);
  EXPECT_EQ((*road)[0].right_node, 2);
  EXPECT_EQ((*road)[2].left_node, 1);
  // A turn adds a node; a short range loses the toilet (right_node -1).
  drive.push_back({{100, 0}, 1.0});
  p.max_range_m = 15;
  p.max_spacing_m = 1000;
  road = BuildRoadNodes(m, drive, p);
  ASSERT_TRUE(road.ok());
  EXPECT_EQ(road->back().pose_index, 101);
  EXPECT_EQ(road->back().right_node, -1);
  p.max_spacing_m = 0;
  EXPECT_FALSE(BuildRoadNodes(m, drive, p).ok());
}

}  // namespace
}  // namespace digmap::reloc
