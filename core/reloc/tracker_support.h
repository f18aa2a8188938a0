// What the two relocalization trackers (filter_tracker.h, mean_merge_tracker.h) share: the
// angle and distance helpers, a spatial hash of candidate positions, the node-pair search
// and the end of a step (decay, drop, best candidate). Internal to core/reloc.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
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

// INVALID_ARGUMENT when the odometry is not finite.
[[nodiscard]] absl::Status CheckOdometry(const Odometry& odometry);
// INVALID_ARGUMENT for a null map, else `params_status`.
[[nodiscard]] absl::Status CheckCreate(const RelocMap* map, absl::Status params_status);

// What both trackers are made of: the map, the params, the candidates and the step
// skeleton. `Derived` provides, privately (befriending this class):
//   void MoveAll(const Odometry&)        -- step 1 on every candidate (odometry checked)
//   void Observe(std::optional<CategoryId> cl, double rl, std::optional<CategoryId> cr,
//                double rr, bool has_left, bool has_right, StepResult&)
//                                        -- the step's observation, sides as observed
//                                           (categories unknown to the map are nullopt)
//   Candidate ToCandidate(const Hypothesis&) const
// Hypothesis has score, confirmations, age and a position x, y.
template <typename Derived, typename Hypothesis, typename Params>
class TrackerBase {
 public:
  // `odometry`: motion since the previous step (ignored on the first step when absent).
  // INVALID_ARGUMENT for non-finite odometry or a negative / non-finite distance.
  [[nodiscard]] absl::StatusOr<StepResult> Step(const std::optional<Odometry>& odometry,
                                                const Observation& observation) {
    if (absl::Status st = CheckObservation(observation); !st.ok()) return st;
    if (odometry) {
      if (absl::Status st = Move(*odometry); !st.ok()) return st;
    }
    ++step_;
    StepResult result;
    result.step = step_;
    const NodeMap& m = map_->map();
    const bool has_l = observation.left.has_value(), has_r = observation.right.has_value();
    result.observation_used = has_l || has_r;
    if (result.observation_used) {
      std::optional<CategoryId> cl, cr;
      if (has_l) cl = m.FindCategory(observation.left->category);
      if (has_r) cr = m.FindCategory(observation.right->category);
      spawn_allowed_ = params_.candidates.spawn_every_step || hyps_.empty();
      self().Observe(cl, has_l ? observation.left->distance_m : 0.0, cr,
                     has_r ? observation.right->distance_m : 0.0, has_l, has_r, result);
    }
    FinishStep(hyps_, params_.candidates.decay, result.observation_used, result,
               [this](const Hypothesis& h) { return self().ToCandidate(h); });
    return result;
  }

  // Moves every candidate by `odometry` (step 1 alone). INVALID_ARGUMENT when not finite.
  [[nodiscard]] absl::Status Move(const Odometry& odometry) {
    if (absl::Status st = CheckOdometry(odometry); !st.ok()) return st;
    self().MoveAll(odometry);
    return absl::OkStatus();
  }

  [[nodiscard]] std::vector<Candidate> candidates() const {
    std::vector<Candidate> out;
    out.reserve(hyps_.size());
    for (const Hypothesis& h : hyps_) out.push_back(self().ToCandidate(h));
    return out;
  }
  [[nodiscard]] int num_candidates() const { return static_cast<int>(hyps_.size()); }
  [[nodiscard]] int steps() const { return step_; }
  [[nodiscard]] const RelocMap& map() const { return *map_; }
  [[nodiscard]] const Params& params() const { return params_; }
  void Reset() {
    hyps_.clear();
    step_ = 0;
  }

 protected:
  TrackerBase(std::shared_ptr<const RelocMap> map, const Params& params)
      : map_(std::move(map)), params_(params) {}

  // The position hash over the candidates, rebuilt with `cell` [m] / added to.
  void BuildHash(double cell) {
    hash_.Build(cell, static_cast<int>(hyps_.size()),
                [this](int k) { return WorldPoint{hyps_[k].x, hyps_[k].y}; });
  }
  void HashInsert(int k) {
    hash_.Insert(k, static_cast<int>(hyps_.size()),
                 [this](int i) { return WorldPoint{hyps_[i].x, hyps_[i].y}; });
  }

  std::shared_ptr<const RelocMap> map_;
  Params params_;
  std::vector<Hypothesis> hyps_;
  int step_ = 0;
  std::int64_t pair_stamp_ = 0;
  bool spawn_allowed_ = true;
  // Scratch, reused across steps.
  std::vector<std::pair<int, int>> pairs_;
  std::vector<int> near_left_, near_right_;
  PositionHash hash_;

 private:
  Derived& self() { return static_cast<Derived&>(*this); }
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

}  // namespace digmap::reloc::tracker_internal
