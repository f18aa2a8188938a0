// What the two relocalization trackers (filter_tracker.h, mean_merge_tracker.h) share: the
// angle and distance helpers, a spatial hash of candidate positions, the node-pair search
// and the end of a step (decay, drop, best candidate). Internal to core/reloc.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <utility>
#include <vector>

#include "core/grid/site_grid.h"
#include "core/reloc/node_index.h"
#include "core/reloc/tracker_types.h"

namespace digmap::reloc::tracker_internal {

inline constexpr double kPi = 3.14159265358979323846;

[[nodiscard]] inline double Hypot(double x, double y) { return std::sqrt(x * x + y * y); }

// `a` in [-pi, pi).
[[nodiscard]] inline double Wrap(double a) {
  if (a >= -kPi && a < kPi) return a;
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

// Unit vector from node c to p and the distance; false when p sits on the node.
[[nodiscard]] inline bool RangeRow(double px, double py, WorldPoint c, double& ux, double& uy,
                                   double& h) {
  const double dx = px - c.x, dy = py - c.y;
  h = Hypot(dx, dy);
  if (h < 1e-6) return false;
  ux = dx / h;
  uy = dy / h;
  return true;
}

// Candidates by position: square cells, open addressing over the cells, a chain of entry
// indices per cell (newest first). Entries are 0..n-1 of the caller's candidate list, whose
// positions `pos(k)` (-> WorldPoint) are read when an entry is inserted (and when the table
// grows, for every entry).
class PositionHash {
 public:
  template <typename Pos>
  void Build(double cell, int n, Pos&& pos) {
    cell_ = cell;
    inv_cell_ = 1.0 / cell;
    std::size_t cap = 64;
    while (cap < 2 * (static_cast<std::size_t>(n) + 16)) cap <<= 1;
    Reset(cap);
    for (int k = 0; k < n; ++k) Insert(k, n, pos);
  }

  // Adds entry k; n = the number of entries now (k included).
  template <typename Pos>
  void Insert(int k, int n, Pos&& pos) {
    if (2 * (used_ + 1) > keys_.size()) {
      // Grow: rebuild with all entries (k included).
      Reset(keys_.size() * 2);
      for (int i = 0; i < n; ++i) InsertNoGrow(i, pos(i));
      return;
    }
    InsertNoGrow(k, pos(k));
  }

  // Calls f(k) for the entries in the cells within `radius` of q.
  template <typename F>
  void ForEachNear(WorldPoint q, double radius, F&& f) const {
    const auto cx0 = static_cast<std::int64_t>(std::floor((q.x - radius) * inv_cell_));
    const auto cx1 = static_cast<std::int64_t>(std::floor((q.x + radius) * inv_cell_));
    const auto cy0 = static_cast<std::int64_t>(std::floor((q.y - radius) * inv_cell_));
    const auto cy1 = static_cast<std::int64_t>(std::floor((q.y + radius) * inv_cell_));
    for (std::int64_t cy = cy0; cy <= cy1; ++cy) {
      for (std::int64_t cx = cx0; cx <= cx1; ++cx) {
        const std::int64_t key = (cx << 32) ^ (cy & 0xffffffffLL);
        std::size_t slot = Slot(key);
        while (keys_[slot] != kEmpty && keys_[slot] != key) slot = (slot + 1) & mask_;
        if (keys_[slot] == kEmpty) continue;
        for (int k = heads_[slot]; k >= 0; k = next_[k]) f(k);
      }
    }
  }

  [[nodiscard]] double cell() const { return cell_; }

 private:
  static constexpr std::int64_t kEmpty = std::numeric_limits<std::int64_t>::min();

  void Reset(std::size_t cap) {
    keys_.assign(cap, kEmpty);
    heads_.assign(cap, -1);
    mask_ = cap - 1;
    used_ = 0;
  }
  [[nodiscard]] std::size_t Slot(std::int64_t key) const {
    return static_cast<std::size_t>((static_cast<std::uint64_t>(key) * 0x9E3779B97F4A7C15ULL) >>
                                    17) &
           mask_;
  }
  void InsertNoGrow(int k, WorldPoint p) {
    const auto cx = static_cast<std::int64_t>(std::floor(p.x * inv_cell_));
    const auto cy = static_cast<std::int64_t>(std::floor(p.y * inv_cell_));
    const std::int64_t key = (cx << 32) ^ (cy & 0xffffffffLL);
    std::size_t slot = Slot(key);
    while (keys_[slot] != kEmpty && keys_[slot] != key) slot = (slot + 1) & mask_;
    if (keys_[slot] == kEmpty) {
      keys_[slot] = key;
      ++used_;
    }
    if (next_.size() <= static_cast<std::size_t>(k)) next_.resize(static_cast<std::size_t>(k) + 1);
    next_[k] = heads_[slot];
    heads_[slot] = k;
  }

  std::vector<std::int64_t> keys_;
  std::vector<int> heads_;
  std::vector<int> next_;  // per entry: the next entry of its cell
  std::size_t mask_ = 0;
  std::size_t used_ = 0;
  double cell_ = 1.0, inv_cell_ = 1.0;
};

// Where a tracking step looks for node pairs: around a candidate's prediction, as far as a
// match may reach [m].
struct SearchDisc {
  double x = 0.0, y = 0.0;
  double slack = 0.0;
};

// Node pairs (left node of `cl`, right node of `cr`, distinct) whose distance d meets the
// triangle relation |rl - rr| - s <= d <= rl + rr + s (s = range_slack + extra_slack), into
// `pairs`: every pair (kAllPairs), the indexed pairs around every left node (kIndexed), or
// with `around` and kIndexed (a tracking step) only pairs with both nodes at about the
// observed distances from one of its discs (sorted, unique). Counts the work in
// result.pairs_checked. `near_left` and `near_right` are scratch.
void CollectPairs(const RelocMap& map, CategoryId cl, double rl, CategoryId cr, double rr,
                  double range_slack, double extra_slack, PairSearch search,
                  const std::vector<SearchDisc>* around, StepResult& result,
                  std::vector<std::pair<int, int>>& pairs, std::vector<int>& near_left,
                  std::vector<int>& near_right);

// INVALID_ARGUMENT naming the side whose distance is negative or not finite.
[[nodiscard]] absl::Status CheckObservation(const Observation& observation);

// The end of a step over candidates `hyps` (with score, confirmations, age): with an
// observation, every score -= decay and candidates below 0 are dropped; every age + 1;
// then the result's counts, convergence and best candidate (highest score, then most
// confirmations, then the earlier one), `to_candidate` making the public view.
template <typename H, typename ToCandidate>
void FinishStep(std::vector<H>& hyps, int decay, bool observation_used, StepResult& result,
                ToCandidate&& to_candidate) {
  if (observation_used) {
    for (H& h : hyps) h.score -= decay;
    hyps.erase(std::remove_if(hyps.begin(), hyps.end(), [](const H& h) { return h.score < 0; }),
               hyps.end());
  }
  for (H& h : hyps) ++h.age;
  result.num_candidates = static_cast<int>(hyps.size());
  result.converged = hyps.size() == 1;
  auto better = [](const H& a, const H& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.confirmations > b.confirmations;  // ties: the earlier (older) one wins
  };
  int best = -1, second = -1;
  for (int k = 0; k < static_cast<int>(hyps.size()); ++k) {
    if (best < 0 || better(hyps[k], hyps[best])) {
      second = best;
      best = k;
    } else if (second < 0 || better(hyps[k], hyps[second])) {
      second = k;
    }
  }
  if (best >= 0) {
    result.best = to_candidate(hyps[best]);
    result.margin = hyps[best].score - (second >= 0 ? hyps[second].score : 0);
  }
}

}  // namespace digmap::reloc::tracker_internal
