// Tests of multi-day fusion: mean over days, half-life weights, windows, incremental updates.
#include "core/fuse/fused_map.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace digmap::fuse {
namespace {

constexpr float kQ = 1.0f / 510.0f + 1e-6f;  // uint8 quantization bound

SiteGrid Grid(int rows, int cols) {
  SiteGrid g;
  g.origin_x = 381000.0;
  g.origin_y = 3951000.0;
  g.rows = rows;
  g.cols = cols;
  return g;
}

Detection Obj(ObjectClass c, std::vector<CellIndex> cells) {
  Detection d;
  d.object_class = c;
  d.footprint.cells = std::move(cells);
  return d;
}

std::vector<Detection> RandomDay(std::mt19937& rng, const SiteGrid& g, int n) {
  std::vector<Detection> out;
  for (int i = 0; i < n; ++i) {
    const ObjectClass c = kAllObjectClasses[rng() % 3];
    const int r = static_cast<int>(rng() % g.rows), col = static_cast<int>(rng() % g.cols);
    std::vector<CellIndex> cells;
    for (int dr = 0; dr < 6; ++dr)
      for (int dc = 0; dc < 10; ++dc) cells.push_back({r + dr, col + dc});
    out.push_back(Obj(c, cells));
  }
  return out;
}

TEST(FusedMapTest, MeanOverDays) {
  auto m = FusedMap::Create(Grid(40, 80));
  ASSERT_TRUE(m.ok());
  ASSERT_TRUE(m->AddDay(DayId{0}, 0.0, {Obj(ObjectClass::kDumpTruck, {{20, 30}})}).ok());
  ASSERT_TRUE(m->AddDay(DayId{1}, 2.0, {}).ok());
  ASSERT_TRUE(m->AddDay(DayId{2}, 4.0, {Obj(ObjectClass::kDumpTruck, {{20, 30}})}).ok());
  const float third = 1.0f / 3.0f;
  EXPECT_NEAR(m->Potential(ObjectClass::kDumpTruck, {20, 30}), 2 * third, 1e-6);
  EXPECT_NEAR(m->Potential(ObjectClass::kDumpTruck, {20, 45}), 2 * third * 0.5f, kQ);
  EXPECT_EQ(m->Potential(ObjectClass::kDumpTruck, {20, 52}), 0.0f);
  EXPECT_EQ(m->Potential(ObjectClass::kBackhoe, {20, 30}), 0.0f);
  EXPECT_EQ(m->num_days(), 3);
  EXPECT_EQ(m->DaysObserved(ObjectClass::kDumpTruck, {{20, 31}}), 2);
  EXPECT_NEAR(m->DayPotential(DayId{0}, ObjectClass::kDumpTruck, {20, 45}), 0.5f, kQ);
}

TEST(FusedMapTest, HalfLifeWeightsNewerDays) {
  FusionParams p;
  p.half_life_days = 1.0;
  auto m = FusedMap::Create(Grid(40, 80), p);
  ASSERT_TRUE(m.ok());
  ASSERT_TRUE(m->AddDay(DayId{0}, 10.0, {Obj(ObjectClass::kSediment, {{20, 30}})}).ok());
  ASSERT_TRUE(m->AddDay(DayId{1}, 11.0, {}).ok());
  // Weights 0.5 and 1 -> 1/3 and 2/3.
  EXPECT_NEAR(m->Potential(ObjectClass::kSediment, {20, 30}), 1.0f / 3.0f, 1e-6);
  const auto w = m->active_weights();
  ASSERT_EQ(w.size(), 2u);
  EXPECT_NEAR(w[0], 1.0 / 3.0, 1e-12);
  ASSERT_TRUE(m->AddDay(DayId{2}, 13.0, {}).ok());
  // Ages 3, 2, 0 -> 1/8, 1/4, 1 -> day 0 has 0.125 / 1.375.
  EXPECT_NEAR(m->Potential(ObjectClass::kSediment, {20, 30}), 0.125 / 1.375, 1e-6);
}

TEST(FusedMapTest, HalfLifeSurvivesLongSpans) {
  FusionParams p;
  p.half_life_days = 0.5;
  auto m = FusedMap::Create(Grid(30, 30), p);
  ASSERT_TRUE(m.ok());
  ASSERT_TRUE(m->AddDay(DayId{0}, 0.0, {Obj(ObjectClass::kSediment, {{15, 15}})}).ok());
  ASSERT_TRUE(m->AddDay(DayId{1}, 100.0, {Obj(ObjectClass::kSediment, {{15, 15}})}).ok());  // 2^200
  EXPECT_NEAR(m->Potential(ObjectClass::kSediment, {15, 15}), 1.0f, 1e-6);
  ASSERT_TRUE(m->AddDay(DayId{2}, 100.5, {}).ok());
  EXPECT_NEAR(m->Potential(ObjectClass::kSediment, {15, 15}), 0.5f / 1.5f, 1e-5);
}

TEST(FusedMapTest, WindowKeepsRecentDaysAndRestoresOnDelete) {
  FusionParams p;
  p.window_days = 2;
  auto m = FusedMap::Create(Grid(40, 80), p);
  ASSERT_TRUE(m.ok());
  ASSERT_TRUE(m->AddDay(DayId{0}, 0.0, {Obj(ObjectClass::kBackhoe, {{10, 10}})}).ok());
  ASSERT_TRUE(m->AddDay(DayId{1}, 1.0, {Obj(ObjectClass::kBackhoe, {{30, 60}})}).ok());
  ASSERT_TRUE(m->AddDay(DayId{2}, 2.0, {Obj(ObjectClass::kBackhoe, {{30, 60}})}).ok());
  EXPECT_EQ(m->active_days(), (std::vector<DayId>{{1}, {2}}));
  EXPECT_EQ(m->Potential(ObjectClass::kBackhoe, {10, 10}), 0.0f);  // moved away
  EXPECT_NEAR(m->Potential(ObjectClass::kBackhoe, {30, 60}), 1.0f, 1e-6);
  ASSERT_TRUE(m->RemoveDay(DayId{2}).ok());
  EXPECT_EQ(m->active_days(), (std::vector<DayId>{{0}, {1}}));
  EXPECT_NEAR(m->Potential(ObjectClass::kBackhoe, {10, 10}), 0.5f, 1e-6);
  EXPECT_EQ(m->RemoveDay(DayId{7}).code(), absl::StatusCode::kNotFound);
}

void ExpectSameFields(const FusedMap& a, const FusedMap& b, const SiteGrid& g) {
  for (ObjectClass c : kAllObjectClasses)
    for (int r = 0; r < g.rows; ++r)
      for (int col = 0; col < g.cols; ++col)
        ASSERT_NEAR(a.Potential(c, {r, col}), b.Potential(c, {r, col}), 2e-6)
            << ObjectClassName(c) << " " << r << "," << col;
}

class IncrementalTest : public ::testing::TestWithParam<double> {};

TEST_P(IncrementalTest, AddDeleteReplaceEqualsFullRecompute) {
  const SiteGrid g = Grid(150, 210);
  FusionParams p;
  p.half_life_days = GetParam();
  std::mt19937 rng(11);
  std::vector<std::vector<Detection>> days;
  for (int i = 0; i < 7; ++i) days.push_back(RandomDay(rng, g, 12));
  auto inc = FusedMap::Create(g, p);
  ASSERT_TRUE(inc.ok());
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(inc->AddDay(DayId{i}, 2.0 * i, days[i]).ok());
  ASSERT_TRUE(inc->RemoveDay(DayId{2}).ok());
  ASSERT_TRUE(inc->AddDay(DayId{4}, 8.0, days[6]).ok());  // replace day 4's detections
  ASSERT_TRUE(inc->RemoveDay(DayId{0}).ok());
  auto full = FusedMap::Create(g, p);
  ASSERT_TRUE(full.ok());
  for (int i : {1, 3, 5}) ASSERT_TRUE(full->AddDay(DayId{i}, 2.0 * i, days[i]).ok());
  ASSERT_TRUE(full->AddDay(DayId{4}, 8.0, days[6]).ok());
  ExpectSameFields(*inc, *full, g);
}

INSTANTIATE_TEST_SUITE_P(HalfLives, IncrementalTest, ::testing::Values(0.0, 3.0));

TEST(FusedMapTest, MatchesDenseReferenceWithinQuantization) {
  const SiteGrid g = Grid(120, 160);
  std::mt19937 rng(5);
  auto m = FusedMap::Create(g);
  ASSERT_TRUE(m.ok());
  std::vector<Layer> dense;
  for (int i = 0; i < 4; ++i) {
    auto d = RandomDay(rng, g, 10);
    ASSERT_TRUE(m->AddDay(DayId{i}, i, d).ok());
    auto f = DayClassField(g, d, ObjectClass::kSediment);
    ASSERT_TRUE(f.ok());
    dense.push_back(*f);
  }
  const Layer snapshot = m->Field(ObjectClass::kSediment).ToLayer();
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      float mean = 0.0f;
      for (const Layer& l : dense) mean += l.at(r, c) / 4.0f;
      ASSERT_NEAR(m->Potential(ObjectClass::kSediment, {r, c}), mean, kQ);
      ASSERT_EQ(snapshot.at(r, c), m->Potential(ObjectClass::kSediment, {r, c}));
    }
}

TEST(FusedMapTest, RemovingEveryDayGivesZero) {
  auto m = FusedMap::Create(Grid(30, 30));
  ASSERT_TRUE(m.ok());
  ASSERT_TRUE(m->AddDay(DayId{0}, 0.0, {Obj(ObjectClass::kSediment, {{15, 15}})}).ok());
  ASSERT_TRUE(m->RemoveDay(DayId{0}).ok());
  EXPECT_EQ(m->Potential(ObjectClass::kSediment, {15, 15}), 0.0f);
  EXPECT_TRUE(m->Field(ObjectClass::kSediment).empty());
}

TEST(FusedMapTest, CancelledAddLeavesMapUnchanged) {
  auto m = FusedMap::Create(Grid(100, 100));
  ASSERT_TRUE(m.ok());
  std::mt19937 rng(1);
  CancelToken t;
  t.Cancel();
  EXPECT_EQ(m->AddDay(DayId{0}, 0.0, RandomDay(rng, m->grid(), 200), t).code(),
            absl::StatusCode::kCancelled);
  EXPECT_EQ(m->num_days(), 0);
  EXPECT_FALSE(m->AddDay(DayId{0}, NAN, {}).ok());
}

TEST(FusedMapTest, RejectsBadParams) {
  FusionParams p;
  p.window_days = -1;
  EXPECT_FALSE(FusedMap::Create(Grid(4, 4), p).ok());
  p = {};
  p.half_life_days = -2;
  EXPECT_FALSE(FusedMap::Create(Grid(4, 4), p).ok());
}

}  // namespace
}  // namespace digmap::fuse
