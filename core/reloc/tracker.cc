// RelocTracker: the tracker its params pick.
#include "core/reloc/tracker.h"

namespace digmap::reloc {

absl::Status TrackerParams::Validate() const {
  return update == RepeatUpdate::kFilter ? filter.Validate() : mean_merge.Validate();
}

absl::StatusOr<RelocTracker> RelocTracker::Create(std::shared_ptr<const RelocMap> map,
                                                  const TrackerParams& params) {
  if (params.update == RepeatUpdate::kFilter) {
    auto t = FilterTracker::Create(std::move(map), params.filter);
    if (!t.ok()) return t.status();
    return RelocTracker(std::move(*t), params);
  }
  auto t = MeanMergeTracker::Create(std::move(map), params.mean_merge);
  if (!t.ok()) return t.status();
  return RelocTracker(std::move(*t), params);
}

absl::StatusOr<StepResult> RelocTracker::Step(const std::optional<Odometry>& odometry,
                                              const Observation& observation) {
  return std::visit([&](auto& t) { return t.Step(odometry, observation); }, impl_);
}

absl::Status RelocTracker::Move(const Odometry& odometry) {
  return std::visit([&](auto& t) { return t.Move(odometry); }, impl_);
}

std::vector<Candidate> RelocTracker::candidates() const {
  return std::visit([](const auto& t) { return t.candidates(); }, impl_);
}

int RelocTracker::num_candidates() const {
  return std::visit([](const auto& t) { return t.num_candidates(); }, impl_);
}

int RelocTracker::steps() const {
  return std::visit([](const auto& t) { return t.steps(); }, impl_);
}

const RelocMap& RelocTracker::map() const {
  return std::visit([](const auto& t) -> const RelocMap& { return t.map(); }, impl_);
}

void RelocTracker::Reset() {
  std::visit([](auto& t) { t.Reset(); }, impl_);
}

}  // namespace digmap::reloc
