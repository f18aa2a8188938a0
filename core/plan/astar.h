// A* (8-connected, octile heuristic) over a Costmap, with a reusable workspace.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/grid/site_grid.h"
#include "core/plan/costmap.h"

namespace digmap::plan {

// Per-cell search buffers (g-costs with generation stamps, parents, the open list), kept
// between searches: first touch of fresh memory costs ~10 us per 4 KiB page, so a reused
// workspace saves ~0.4 s per search on a 4000 x 4000 grid. Not thread-safe: one per thread.
class PlannerWorkspace {
 public:
  PlannerWorkspace() = default;
  // Bytes held.
  [[nodiscard]] std::size_t bytes() const;

 private:
  friend class AStarSearcher;
  struct Node {
    float g;
    std::uint32_t stamp;  // == base_: g valid (open); == base_ + 1: closed; else unseen
  };
  struct Entry {
    float f;
    float g;  // g at push time; stale when the node's g has improved since
    std::uint32_t idx;
  };
  void Prepare(std::size_t padded_cells);
  std::vector<Node> nodes_;
  std::vector<std::uint8_t> parent_;  // direction of the move into the cell
  // Open list: a ring of buckets of width delta (cell / 64) in f, last in first out inside
  // a bucket. With a consistent heuristic f only grows and every open f lies within one
  // step's cost of the current minimum, so a ring of that span suffices. Order within a
  // bucket is only approximate, so nodes are reopened when a cheaper g turns up and the
  // search runs until no bucket below the goal's f is left: the result stays optimal.
  std::vector<std::vector<Entry>> buckets_;
  std::uint32_t base_ = 0;
};

enum class CostMode {
  kSemantic,      // Costmap::Cost
  kObstacleOnly,  // Costmap::PlainCost
};

struct SearchOptions {
  CostMode mode = CostMode::kSemantic;
  double heuristic_weight = 1.0;  // 1 = A* (optimal); 0 = Dijkstra; > 1 = weighted A*
  int cancel_poll_interval = 4096;  // expansions between CancelToken checks
};

struct GridPath {
  std::vector<CellIndex> cells;  // start .. goal, 8-connected
  double cost = 0.0;             // sum over edges of step [m] x mean of the two cell costs
  double length_m = 0.0;
  std::int64_t expansions = 0;   // nodes taken off the open list and expanded
};

// Optimal (for heuristic_weight <= 1) path between two cells. Edge cost = step length [m]
// x mean of the two cells' costs; heuristic = octile distance [m] x 1 (the least cell cost),
// consistent, so the result is optimal. Typed failures (plan_failure.h): kStartOutside,
// kGoalOutside, kStartOccupied, kGoalOccupied (lethal cells), kNoPath, kCancelled,
// kDeadlineExceeded.
[[nodiscard]] absl::StatusOr<GridPath> AStar(const Costmap& costmap, CellIndex start,
                                             CellIndex goal, PlannerWorkspace& workspace,
                                             const SearchOptions& options = {},
                                             const CancelToken& cancel = {});

// Cost of a cell path under `mode` (same edge costs as AStar), in double.
[[nodiscard]] double PathCost(const Costmap& costmap, const std::vector<CellIndex>& cells,
                              CostMode mode);

}  // namespace digmap::plan
