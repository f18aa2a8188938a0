// Relocalization in a sparse semantic map by circle intersections (sparse-map paper, 4.2):
// the tracker a session runs, one of two algorithms with their own params and state --
// FilterTracker (a Kalman filter per candidate; the default and digmapd's) or
// MeanMergeTracker (the paper's averaging repeats; the reference). docs/relocalization.md
// has both measured.
#pragma once

#include <memory>
#include <optional>
#include <variant>
#include <vector>

#include "absl/status/statusor.h"
#include "core/reloc/filter_tracker.h"
#include "core/reloc/mean_merge_tracker.h"
#include "core/reloc/node_index.h"
#include "core/reloc/tracker_types.h"

namespace digmap::reloc {

struct TrackerParams {
  RepeatUpdate update = RepeatUpdate::kFilter;  // which tracker
  FilterParams filter;                          // used by kFilter
  MeanMergeParams mean_merge;                   // used by kMeanMerge

  // The shared rules of the tracker `update` picks.
  [[nodiscard]] CandidateParams& candidates() {
    return update == RepeatUpdate::kFilter ? filter.candidates : mean_merge.candidates;
  }
  [[nodiscard]] const CandidateParams& candidates() const {
    return update == RepeatUpdate::kFilter ? filter.candidates : mean_merge.candidates;
  }
  // The params of the tracker `update` picks: INVALID_ARGUMENT naming the bad field.
  [[nodiscard]] absl::Status Validate() const;
};

// One vehicle's relocalization by the tracker its params pick (see FilterTracker and
// MeanMergeTracker for the steps). Not thread-safe (SessionManager serializes per session).
class RelocTracker {
 public:
  // INVALID_ARGUMENT for bad params or a null map.
  [[nodiscard]] static absl::StatusOr<RelocTracker> Create(std::shared_ptr<const RelocMap> map,
                                                           const TrackerParams& params = {});

  // `odometry`: motion since the previous step (ignored on the first step when absent).
  // INVALID_ARGUMENT for non-finite odometry or a negative / non-finite distance.
  [[nodiscard]] absl::StatusOr<StepResult> Step(const std::optional<Odometry>& odometry,
                                                const Observation& observation);
  // Moves every candidate by `odometry`. INVALID_ARGUMENT when not finite.
  [[nodiscard]] absl::Status Move(const Odometry& odometry);

  [[nodiscard]] std::vector<Candidate> candidates() const;
  [[nodiscard]] int num_candidates() const;
  [[nodiscard]] int steps() const;
  [[nodiscard]] const RelocMap& map() const;
  [[nodiscard]] const TrackerParams& params() const { return params_; }
  void Reset();

 private:
  using Impl = std::variant<FilterTracker, MeanMergeTracker>;
  RelocTracker(Impl impl, const TrackerParams& params)
      : impl_(std::move(impl)), params_(params) {}

  Impl impl_;
  TrackerParams params_;
};

}  // namespace digmap::reloc
