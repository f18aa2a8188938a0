// Tests of the node map file (text, paper format) and the binary API form.
#include "core/reloc/map_file.h"

#include <iostream>
#include <random>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace digmap::reloc {
namespace {

using ::testing::HasSubstr;

NodeMap RandomMap(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1000.0);
  const char* cats[] = {"dump_truck", "construction_material", "site_office", "toilet", "pole"};
  NodeMap m;
  for (int i = 0; i < n; ++i) {
    EXPECT_TRUE(m.AddNode(cats[i % 5], {381000.0 + u(rng), 3951000.0 + u(rng)}).ok());
  }
  return m;
}

TEST(MapFileTest, TextMatchesPaperFormat) {
  NodeMap m;
  ASSERT_TRUE(m.AddNode("pole", {0, 0}).ok());
  ASSERT_TRUE(m.AddNode("toilet", {3, 4}).ok());
  EXPECT_EQ(ExportMapText(m), "pole, 0, 0: 0.000, 5.000\ntoilet, 3, 4: 5.000, 0.000\n");
}

TEST(MapFileTest, TextRoundTripIsExact) {
  const NodeMap m = RandomMap(200, 3);
  const std::string text = ExportMapText(m);
  auto back = ImportMapText(text);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, m);
  std::cout << "text map file, 200 nodes: " << text.size() << " bytes, " << text.size() / 200.0
            << " bytes/node\n";
}

TEST(MapFileTest, BinaryRoundTripAndSize) {
  for (int n : {0, 1, 1000}) {
    const NodeMap m = RandomMap(n, 5);
    const std::string bin = EncodeMapBinary(m);
    auto back = DecodeMapBinary(bin);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->nodes(), m.nodes());
    EXPECT_EQ(back->categories(), m.categories());
    if (n == 1000) {
      // 18 bytes per node plus the header and category table.
      EXPECT_EQ(bin.size(),
                4 + 1 + 2 + (1 + 10) + (1 + 21) + (1 + 11) + (1 + 6) + (1 + 4) + 4 + 18000u);
      const std::string text = ExportMapText(m);
      std::cout << "1000 nodes: text " << text.size() / 1000.0 << " bytes/node, binary "
                << bin.size() / 1000.0 << " bytes/node\n";
    }
  }
  const std::string bin = EncodeMapBinary(RandomMap(3, 1));
  EXPECT_THAT(std::string(DecodeMapBinary(bin.substr(0, bin.size() - 1)).status().message()),
              HasSubstr("truncated"));
  EXPECT_THAT(std::string(DecodeMapBinary("XXXX").status().message()), HasSubstr("magic"));
  EXPECT_THAT(std::string(DecodeMapBinary(bin + "z").status().message()), HasSubstr("trailing"));
  std::string bad_cat = bin;
  bad_cat[bad_cat.size() - 18] = 9;  // last node's category id -> 9
  EXPECT_THAT(std::string(DecodeMapBinary(bad_cat).status().message()), HasSubstr("out of range"));
}

struct BadFile {
  const char* name;
  const char* text;
  const char* expect;  // substring of the message
};

class MalformedMapFileTest : public ::testing::TestWithParam<BadFile> {};

TEST_P(MalformedMapFileTest, RejectedWithLineAndReason) {
  auto r = ImportMapText(GetParam().text);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()), HasSubstr(GetParam().expect));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, MalformedMapFileTest,
    ::testing::Values(
        BadFile{"NoColon", "pole, 0, 0 0\n", "line 1: expected exactly one ':'"},
        BadFile{"TwoColons", "pole, 0, 0: 0: 0\n", "line 1: expected exactly one ':'"},
        BadFile{"TwoFields", "pole, 0: 0\n", "line 1: expected 'Category, x, y' before ':', got 2"},
        BadFile{"BadCategory", "po le, 0, 0: 0\n", "line 1: bad category name 'po le'"},
        BadFile{"BadX", "pole, abc, 0: 0\n", "line 1: x 'abc' is not a finite number"},
        BadFile{"NanY", "pole, 0, nan: 0\n", "line 1: y 'nan' is not a finite number"},
        BadFile{"BadDistance", "# header\npole, 0, 0: 0, x\ncone, 1, 0: 1, 0\n",
                "line 2: distance d2 'x' is not a finite number"},
        BadFile{"MissingDistance", "pole, 0, 0: -0\ncone, 1, 0: 1, 0\n",
                "line 1: has 1 distances, expected 2"},
        BadFile{"Negative", "pole, 0, 0: 0, -1\ncone, 1, 0: 1, 0\n",
                "line 1: distance d2 is negative"},
        BadFile{"TrailingComma", "pole, 0, 0: 0,\n", "line 1: distance d2 is empty"},
        BadFile{"WrongCount", "pole, 0, 0: 0, 1\n\ncone, 1, 0: 1\n",
                "line 3: has 1 distances, expected 2"},
        BadFile{"Diagonal", "pole, 0, 0: 0.5, 1\ncone, 1, 0: 1, 0\n",
                "line 1: diagonal distance d1 = 0.5, expected 0"},
        BadFile{"Asymmetric", "pole, 0, 0: 0, 5\ncone, 5, 0: 4, 0\n",
                "line 2: distance d1 = 4 differs from line 1's d2 = 5 (matrix not symmetric)"},
        BadFile{"DisagreesWithPositions", "pole, 0, 0: 0, 6\ncone, 5, 0: 6, 0\n",
                "line 1: distance d2 = 6 disagrees with the positions"},
        BadFile{"Empty", "\n# nothing\n", "no nodes"}),
    [](const ::testing::TestParamInfo<BadFile>& info) { return info.param.name; });

TEST(MapFileTest, ToleratesRoundedDistancesAndSpacing) {
  auto r = ImportMapText("  pole ,0,0 :0,1.414\r\ncone, 1, 1: 1.41, 0\n");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->size(), 2u);
  MapImportParams strict;
  strict.distance_tolerance_m = 0.001;
  EXPECT_FALSE(ImportMapText("pole,0,0:0,1.414\ncone,1,1:1.41,0\n", strict).ok());
}

}  // namespace
}  // namespace digmap::reloc
