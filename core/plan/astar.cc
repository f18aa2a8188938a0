// A* over the padded costmap arrays: 4-ary heap with lazy deletion, generation stamps.
#include "core/plan/astar.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/plan/plan_failure.h"

namespace digmap::plan {

std::size_t PlannerWorkspace::bytes() const {
  std::size_t b = nodes_.capacity() * sizeof(Node) + parent_.capacity();
  for (const auto& q : buckets_) b += q.capacity() * sizeof(Entry);
  return b;
}

void PlannerWorkspace::Prepare(std::size_t padded_cells) {
  if (nodes_.size() < padded_cells) {
    nodes_.assign(padded_cells, Node{0.0f, 0});
    parent_.resize(padded_cells);
    base_ = 0;
  }
  if (base_ >= 0xFFFFFFF0u) {
    std::fill(nodes_.begin(), nodes_.end(), Node{0.0f, 0});
    base_ = 0;
  }
  base_ += 2;
  for (auto& q : buckets_) q.clear();
}

class AStarSearcher {
 public:
  using Entry = PlannerWorkspace::Entry;
  // The bucket ring of PlannerWorkspace (see astar.h).
  class OpenList {
   public:
    OpenList(std::vector<std::vector<Entry>>& buckets, double delta, double span, float f0)
        : buckets_(buckets), inv_delta_(1.0 / delta) {
      std::size_t r = 2;
      while (static_cast<double>(r) * delta < span + 2.0 * delta) r <<= 1;
      if (buckets_.size() < r) buckets_.resize(r);
      mask_ = r - 1;
      cur_ = Bucket(f0);
    }
    [[nodiscard]] bool empty() const { return count_ == 0; }
    inline void Push(const Entry& e) {
      // Rounding can put f a hair below the current bucket; a span overflow cannot happen
      // with the span computed from the costmap's largest cost (clamped defensively).
      std::int64_t b = std::max(cur_, Bucket(e.f));
      b = std::min<std::int64_t>(b, cur_ + static_cast<std::int64_t>(mask_));
      buckets_[static_cast<std::size_t>(b) & mask_].push_back(e);
      ++count_;
    }
    // Last in, first out within the lowest non-empty bucket.
    inline Entry Pop() {
      while (buckets_[static_cast<std::size_t>(cur_) & mask_].empty()) ++cur_;
      auto& q = buckets_[static_cast<std::size_t>(cur_) & mask_];
      const Entry e = q.back();
      q.pop_back();
      --count_;
      return e;
    }
    [[nodiscard]] std::int64_t current() const { return cur_; }
    [[nodiscard]] std::int64_t Bucket(float f) const {
      return static_cast<std::int64_t>(static_cast<double>(f) * inv_delta_);
    }

   private:
    std::vector<std::vector<Entry>>& buckets_;
    double inv_delta_;
    std::size_t mask_ = 0;
    std::int64_t cur_ = 0;
    std::size_t count_ = 0;
  };

  template <bool kSemantic>
  static absl::StatusOr<GridPath> Run(const Costmap& cm, CellIndex start, CellIndex goal,
                                      PlannerWorkspace& ws, const SearchOptions& opt,
                                      const CancelToken& cancel) {
    const int stride = cm.stride();
    const std::size_t np = static_cast<std::size_t>(cm.grid().rows + 2) * stride;
    ws.Prepare(np);
    const float* cost = cm.padded_cost();
    const float cs = static_cast<float>(cm.grid().cell_size);
    const float diag = cs * static_cast<float>(M_SQRT2);
    const std::int64_t off[8] = {-1, 1, -stride, stride, -stride - 1, -stride + 1, stride - 1,
                                 stride + 1};
    const float half_step[8] = {cs / 2, cs / 2, cs / 2, cs / 2, diag / 2, diag / 2, diag / 2, diag / 2};
    const float hw = static_cast<float>(opt.heuristic_weight);
    const float hs = hw * cs, hd = hw * (diag - cs);
    const int gr = goal.row + 1, gc = goal.col + 1;
    auto cell_cost = [&](std::size_t i) -> float {
      if constexpr (kSemantic) {
        return cost[i];
      } else {
        return cost[i] == kLethalCost ? kLethalCost : 1.0f;
      }
    };
    const int dr_of[8] = {0, 0, -1, 1, -1, -1, 1, 1};
    const int dc_of[8] = {-1, 1, 0, 0, -1, 1, -1, 1};
    auto heuristic_rc = [&](int r, int c) -> float {
      const int dr = std::abs(r - gr), dc = std::abs(c - gc);
      const int mx = std::max(dr, dc), mn = std::min(dr, dc);
      return hs * static_cast<float>(mx) + hd * static_cast<float>(mn);
    };
    const std::uint32_t open = ws.base_, closed = ws.base_ + 1;
    PlannerWorkspace::Node* nodes = ws.nodes_.data();
    std::uint8_t* parent = ws.parent_.data();
    const std::size_t s = static_cast<std::size_t>(cm.Padded(start));
    const std::size_t t = static_cast<std::size_t>(cm.Padded(goal));
    nodes[s] = {0.0f, open};
    const float hs0 = heuristic_rc(start.row + 1, start.col + 1);
    // Largest f increase along one edge: step x (max cell cost) + the heuristic's drop.
    const float max_cost = kSemantic ? cm.max_cost() : 1.0f;
    const double span = static_cast<double>(diag) * (static_cast<double>(max_cost) + std::max(1.0, opt.heuristic_weight)) + 1e-3;
    OpenList open_list(ws.buckets_, cs / 64.0, span, hs0);
    open_list.Push({hs0, 0.0f, static_cast<std::uint32_t>(s)});
    // Neighbour order: the move most towards the goal is pushed last, so it comes off the
    // LIFO bucket first (the usual "deepest first" tie-breaking).
    int order[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    {
      const double gx = goal.col - start.col, gy = goal.row - start.row;
      std::sort(order, order + 8, [&](int a, int b) {
        const double da = (dc_of[a] * gx + dr_of[a] * gy) / std::hypot(dc_of[a], dr_of[a]);
        const double db = (dc_of[b] * gx + dr_of[b] * gy) / std::hypot(dc_of[b], dr_of[b]);
        return da < db;
      });
    }
    std::int64_t expansions = 0;
    int poll = opt.cancel_poll_interval;
    bool found = false;
    float best_goal = kLethalCost;
    std::int64_t goal_bucket = 0;
    while (!open_list.empty()) {
      const Entry e = open_list.Pop();
      // Buckets are only ordered to within delta, so a node can be closed with a g that a
      // later, slightly cheaper path improves: such nodes are reopened. The search ends
      // once every bucket that could still hold a cheaper route to the goal is done.
      if (found && open_list.current() > goal_bucket) break;
      const std::size_t u = e.idx;
      PlannerWorkspace::Node& nu = nodes[u];
      if (nu.stamp != open || e.g != nu.g) continue;  // stale entry
      if (found && e.f >= best_goal) continue;        // cannot improve the goal
      nu.stamp = closed;
      if (u == t) {
        found = true;
        best_goal = nu.g;
        goal_bucket = open_list.Bucket(best_goal);
        continue;
      }
      ++expansions;
      if (--poll <= 0) {
        poll = opt.cancel_poll_interval;
        const absl::Status st = cancel.Check();
        if (!st.ok()) {
          return PlanFailureStatus(st.code() == absl::StatusCode::kCancelled
                                       ? PlanFailure::kCancelled
                                       : PlanFailure::kDeadlineExceeded,
                                   absl::StrCat("A*: ", std::string(st.message()), " after ",
                                                expansions, " expansions"));
        }
      }
      const float gu = nu.g;
      const float cu = cell_cost(u);
      const int ur = static_cast<int>(u / static_cast<std::size_t>(stride));
      const int uc = static_cast<int>(u - static_cast<std::size_t>(ur) * stride);
      for (int j = 0; j < 8; ++j) {
        const int k = order[j];
        const std::size_t v = static_cast<std::size_t>(static_cast<std::int64_t>(u) + off[k]);
        const float cv = cell_cost(v);
        if (cv == kLethalCost) continue;
        PlannerWorkspace::Node& nv = nodes[v];
        const float g = gu + half_step[k] * (cu + cv);
        if ((nv.stamp == open || nv.stamp == closed) && g >= nv.g) continue;
        nv.g = g;
        nv.stamp = open;
        parent[v] = static_cast<std::uint8_t>(k);
        const float h = heuristic_rc(ur + dr_of[k], uc + dc_of[k]);
        open_list.Push({g + h, g, static_cast<std::uint32_t>(v)});
      }
    }
    if (!found)
      return PlanFailureStatus(PlanFailure::kNoPath,
                               absl::StrCat("no path from (", start.row, ",", start.col, ") to (",
                                            goal.row, ",", goal.col, ") after ", expansions,
                                            " expansions"));
    GridPath path;
    path.expansions = expansions;
    for (std::size_t i = t;; i = static_cast<std::size_t>(static_cast<std::int64_t>(i) - off[parent[i]])) {
      path.cells.push_back(cm.FromPadded(static_cast<std::int64_t>(i)));
      if (i == s) break;
    }
    std::reverse(path.cells.begin(), path.cells.end());
    path.cost = PathCost(cm, path.cells, opt.mode);
    for (std::size_t i = 1; i < path.cells.size(); ++i) {
      const bool d = path.cells[i].row != path.cells[i - 1].row &&
                     path.cells[i].col != path.cells[i - 1].col;
      path.length_m += d ? cm.grid().cell_size * M_SQRT2 : cm.grid().cell_size;
    }
    return path;
  }
};

absl::StatusOr<GridPath> AStar(const Costmap& costmap, CellIndex start, CellIndex goal,
                               PlannerWorkspace& workspace, const SearchOptions& options,
                               const CancelToken& cancel) {
  const SiteGrid& g = costmap.grid();
  if (!g.Contains(start))
    return PlanFailureStatus(PlanFailure::kStartOutside,
                             absl::StrCat("start cell (", start.row, ",", start.col, ") outside the ",
                                          g.rows, "x", g.cols, " grid"));
  if (!g.Contains(goal))
    return PlanFailureStatus(PlanFailure::kGoalOutside,
                             absl::StrCat("goal cell (", goal.row, ",", goal.col, ") outside the ",
                                          g.rows, "x", g.cols, " grid"));
  if (costmap.IsLethal(start))
    return PlanFailureStatus(PlanFailure::kStartOccupied,
                             absl::StrCat("start cell (", start.row, ",", start.col,
                                          ") is an obstacle or too close to one"));
  if (costmap.IsLethal(goal))
    return PlanFailureStatus(PlanFailure::kGoalOccupied,
                             absl::StrCat("goal cell (", goal.row, ",", goal.col,
                                          ") is an obstacle or too close to one"));
  if (!(options.heuristic_weight >= 0.0) || options.cancel_poll_interval < 1)
    return absl::InvalidArgumentError("SearchOptions: heuristic_weight >= 0, poll interval >= 1");
  if (options.mode == CostMode::kSemantic)
    return AStarSearcher::Run<true>(costmap, start, goal, workspace, options, cancel);
  return AStarSearcher::Run<false>(costmap, start, goal, workspace, options, cancel);
}

double PathCost(const Costmap& costmap, const std::vector<CellIndex>& cells, CostMode mode) {
  double total = 0.0;
  const double cs = costmap.grid().cell_size;
  for (std::size_t i = 1; i < cells.size(); ++i) {
    const CellIndex a = cells[i - 1], b = cells[i];
    const bool d = a.row != b.row && a.col != b.col;
    const double ca = mode == CostMode::kSemantic ? costmap.Cost(a) : costmap.PlainCost(a);
    const double cb = mode == CostMode::kSemantic ? costmap.Cost(b) : costmap.PlainCost(b);
    total += (d ? cs * M_SQRT2 : cs) * 0.5 * (ca + cb);
  }
  return total;
}

}  // namespace digmap::plan
