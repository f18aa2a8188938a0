// A* against a Dijkstra reference, typed failures, workspace reuse.
#include "core/plan/astar.h"

#include <queue>
#include <random>

#include <gtest/gtest.h>

#include "core/plan/plan_failure.h"
#include "test_maps.h"

namespace digmap::plan {
namespace {

using testing::FillRect;
using testing::Grid;
using testing::MakeSemantic;

// Textbook Dijkstra in double with std::priority_queue over the same graph.
double ReferenceDijkstra(const Costmap& cm, CellIndex s, CellIndex t, CostMode mode) {
  const SiteGrid& g = cm.grid();
  std::vector<double> dist(static_cast<std::size_t>(g.num_cells()), 1e300);
  using QE = std::pair<double, std::int64_t>;
  std::priority_queue<QE, std::vector<QE>, std::greater<>> q;
  auto cost = [&](CellIndex c) -> double {
    return mode == CostMode::kSemantic ? cm.Cost(c) : cm.PlainCost(c);
  };
  dist[g.LinearIndex(s)] = 0.0;
  q.push({0.0, g.LinearIndex(s)});
  while (!q.empty()) {
    auto [d, i] = q.top();
    q.pop();
    if (d > dist[i]) continue;
    const CellIndex u = g.FromLinear(i);
    if (u == t) return d;
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        if (!dr && !dc) continue;
        const CellIndex v{u.row + dr, u.col + dc};
        if (!g.Contains(v) || std::isinf(cost(v))) continue;
        const double step = (dr && dc ? M_SQRT2 : 1.0) * g.cell_size;
        const double nd = d + step * 0.5 * (cost(u) + cost(v));
        if (nd < dist[g.LinearIndex(v)]) {
          dist[g.LinearIndex(v)] = nd;
          q.push({nd, g.LinearIndex(v)});
        }
      }
  }
  return -1.0;
}

struct RandomMap {
  SiteGrid grid;
  fuse::SemanticMap semantic;
  Layer objects;
};

RandomMap MakeRandom(std::mt19937& rng, int rows, int cols, double obstacle_density) {
  RandomMap m;
  m.grid = Grid(rows, cols);
  Layer pot(rows, cols, 0.0f);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (float& v : pot.values()) v = u(rng) < 0.5f ? u(rng) : 0.0f;
  m.objects = Layer(rows, cols, kMissing);
  for (float& v : m.objects.values()) v = u(rng) < obstacle_density ? 1.0f : kMissing;
  m.semantic = MakeSemantic(m.grid, {{ObjectClass::kSediment, pot}});
  return m;
}

TEST(AStarTest, CostEqualsDijkstraReferenceOnRandomGrids) {
  std::mt19937 rng(42);
  PlannerWorkspace ws;  // reused across all searches and grid sizes
  int compared = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const int rows = 20 + static_cast<int>(rng() % 60), cols = 20 + static_cast<int>(rng() % 60);
    RandomMap m = MakeRandom(rng, rows, cols, 0.2);
    CostmapParams p;
    p.inflation_radius_m = 0.0;
    auto cm = Costmap::Build(m.grid, {&m.objects, 0.5f, nullptr}, &m.semantic, p);
    ASSERT_TRUE(cm.ok()) << cm.status();
    for (int q = 0; q < 4; ++q) {
      const CellIndex s{static_cast<int>(rng() % rows), static_cast<int>(rng() % cols)};
      const CellIndex t{static_cast<int>(rng() % rows), static_cast<int>(rng() % cols)};
      if (cm->IsLethal(s) || cm->IsLethal(t)) continue;
      for (CostMode mode : {CostMode::kSemantic, CostMode::kObstacleOnly}) {
        const double ref = ReferenceDijkstra(*cm, s, t, mode);
        SearchOptions opt;
        opt.mode = mode;
        auto a = AStar(*cm, s, t, ws, opt);
        opt.heuristic_weight = 0.0;
        auto d = AStar(*cm, s, t, ws, opt);
        if (ref < 0) {
          EXPECT_EQ(GetPlanFailure(a.status()), PlanFailure::kNoPath);
          EXPECT_EQ(GetPlanFailure(d.status()), PlanFailure::kNoPath);
          continue;
        }
        ASSERT_TRUE(a.ok()) << a.status();
        ASSERT_TRUE(d.ok()) << d.status();
        EXPECT_NEAR(a->cost, ref, 1e-4 * std::max(1.0, ref)) << "trial " << trial;
        EXPECT_NEAR(d->cost, ref, 1e-4 * std::max(1.0, ref));
        EXPECT_LE(a->expansions, d->expansions);
        EXPECT_EQ(a->cells.front(), s);
        EXPECT_EQ(a->cells.back(), t);
        for (std::size_t i = 1; i < a->cells.size(); ++i) {
          EXPECT_LE(std::abs(a->cells[i].row - a->cells[i - 1].row), 1);
          EXPECT_LE(std::abs(a->cells[i].col - a->cells[i - 1].col), 1);
          EXPECT_FALSE(cm->IsLethal(a->cells[i]));
        }
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 40);
}

// Larger grids with strong cost contrasts make the approximate in-bucket order reopen nodes;
// the result must still be optimal.
TEST(AStarTest, OptimalWithReopeningOnLargerGrids) {
  std::mt19937 rng(9);
  PlannerWorkspace ws;
  for (int trial = 0; trial < 3; ++trial) {
    RandomMap m = MakeRandom(rng, 250, 300, 0.1);
    CostmapParams p;
    p.inflation_radius_m = 0.0;
    p.semantic_weight = 20.0;
    auto cm = Costmap::Build(m.grid, {&m.objects, 0.5f, nullptr}, &m.semantic, p);
    ASSERT_TRUE(cm.ok());
    const CellIndex s{1 + trial, 2}, t{247, 290 - trial};
    if (cm->IsLethal(s) || cm->IsLethal(t)) continue;
    const double ref = ReferenceDijkstra(*cm, s, t, CostMode::kSemantic);
    auto a = AStar(*cm, s, t, ws);
    ASSERT_TRUE(a.ok()) << a.status();
    EXPECT_NEAR(a->cost, ref, 1e-5 * ref);
  }
}

TEST(AStarTest, StraightLineOnEmptyGrid) {
  const SiteGrid g = Grid(50, 50);
  Layer obj(50, 50, kMissing);
  auto cm = Costmap::Build(g, {&obj}, nullptr, {});
  ASSERT_TRUE(cm.ok());
  PlannerWorkspace ws;
  auto p = AStar(*cm, {0, 0}, {49, 49}, ws);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p->cost, 49 * M_SQRT2 * 0.25, 1e-4);
  EXPECT_NEAR(p->length_m, 49 * M_SQRT2 * 0.25, 1e-9);
  EXPECT_EQ(p->cells.size(), 50u);
  EXPECT_EQ(p->expansions, 49);  // tie-breaking on h walks the diagonal
}

TEST(AStarTest, TypedFailures) {
  const SiteGrid g = Grid(40, 40);
  Layer obj(40, 40, kMissing);
  FillRect(obj, 0, 20, 40, 21, 1.0f);  // a wall splitting the grid
  obj.at(5, 5) = 1.0f;
  CostmapParams p;
  p.inflation_radius_m = 0.3;
  auto cm = Costmap::Build(g, {&obj}, nullptr, p);
  ASSERT_TRUE(cm.ok());
  PlannerWorkspace ws;
  EXPECT_EQ(GetPlanFailure(AStar(*cm, {-1, 3}, {3, 3}, ws).status()), PlanFailure::kStartOutside);
  EXPECT_EQ(GetPlanFailure(AStar(*cm, {3, 3}, {3, 40}, ws).status()), PlanFailure::kGoalOutside);
  EXPECT_EQ(GetPlanFailure(AStar(*cm, {5, 5}, {3, 3}, ws).status()), PlanFailure::kStartOccupied);
  EXPECT_EQ(GetPlanFailure(AStar(*cm, {5, 6}, {3, 3}, ws).status()), PlanFailure::kStartOccupied)
      << "inflated";
  EXPECT_EQ(GetPlanFailure(AStar(*cm, {3, 3}, {5, 5}, ws).status()), PlanFailure::kGoalOccupied);
  const auto np = AStar(*cm, {3, 3}, {3, 30}, ws);
  EXPECT_EQ(GetPlanFailure(np.status()), PlanFailure::kNoPath);
  EXPECT_EQ(np.status().code(), absl::StatusCode::kNotFound);
  CancelToken t;
  t.Cancel();
  SearchOptions opt;
  opt.cancel_poll_interval = 1;
  const auto c = AStar(*cm, {3, 3}, {30, 10}, ws, opt, t);
  EXPECT_EQ(GetPlanFailure(c.status()), PlanFailure::kCancelled);
  EXPECT_EQ(c.status().code(), absl::StatusCode::kCancelled);
  const auto d = AStar(*cm, {3, 3}, {30, 10}, ws, opt,
                       CancelToken::WithDeadline(CancelToken::Clock::now()));
  EXPECT_EQ(GetPlanFailure(d.status()), PlanFailure::kDeadlineExceeded);
  // The workspace is still good after failures.
  EXPECT_TRUE(AStar(*cm, {3, 3}, {30, 10}, ws).ok());
  EXPECT_EQ(PlanFailureName(PlanFailure::kGoalOccupied), "goal_occupied");
  EXPECT_EQ(GetPlanFailure(absl::InternalError("x")), std::nullopt);
}

TEST(AStarTest, SemanticCostDetoursAroundOccupiedArea) {
  const SiteGrid g = Grid(60, 100);
  Layer obj(60, 100, kMissing);
  Layer pot(60, 100, 0.0f);
  FillRect(pot, 10, 40, 50, 60, 1.0f);  // occupied band across the straight line
  const fuse::SemanticMap sm = MakeSemantic(g, {{ObjectClass::kSediment, pot}});
  CostmapParams p;
  p.semantic_weight = 4.0;
  auto cm = Costmap::Build(g, {&obj}, &sm, p);
  ASSERT_TRUE(cm.ok());
  PlannerWorkspace ws;
  SearchOptions sem, plain;
  plain.mode = CostMode::kObstacleOnly;
  auto a = AStar(*cm, {30, 5}, {30, 95}, ws, sem);
  auto b = AStar(*cm, {30, 5}, {30, 95}, ws, plain);
  ASSERT_TRUE(a.ok() && b.ok());
  int in_a = 0, in_b = 0;
  for (auto c : a->cells) in_a += cm->IsOccupiedArea(c);
  for (auto c : b->cells) in_b += cm->IsOccupiedArea(c);
  EXPECT_EQ(in_a, 0);
  EXPECT_EQ(in_b, 20);
  EXPECT_NEAR(b->cost, 90 * 0.25, 1e-4);
}

}  // namespace
}  // namespace digmap::plan
