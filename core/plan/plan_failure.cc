// Typed planning failures.
#include "core/plan/plan_failure.h"

#include "absl/strings/cord.h"

namespace digmap::plan {
namespace {

constexpr char kPayloadUrl[] = "type.digmap/plan.failure";
constexpr PlanFailure kAll[] = {PlanFailure::kStartOutside,  PlanFailure::kGoalOutside,
                                PlanFailure::kStartOccupied, PlanFailure::kGoalOccupied,
                                PlanFailure::kNoPath,        PlanFailure::kCancelled,
                                PlanFailure::kDeadlineExceeded};

absl::StatusCode CodeOf(PlanFailure f) {
  switch (f) {
    case PlanFailure::kStartOutside:
    case PlanFailure::kGoalOutside:
      return absl::StatusCode::kOutOfRange;
    case PlanFailure::kStartOccupied:
    case PlanFailure::kGoalOccupied:
      return absl::StatusCode::kFailedPrecondition;
    case PlanFailure::kNoPath:
      return absl::StatusCode::kNotFound;
    case PlanFailure::kCancelled:
      return absl::StatusCode::kCancelled;
    case PlanFailure::kDeadlineExceeded:
      return absl::StatusCode::kDeadlineExceeded;
  }
  return absl::StatusCode::kUnknown;
}

}  // namespace

std::string_view PlanFailureName(PlanFailure f) {
  switch (f) {
    case PlanFailure::kStartOutside: return "start_outside";
    case PlanFailure::kGoalOutside: return "goal_outside";
    case PlanFailure::kStartOccupied: return "start_occupied";
    case PlanFailure::kGoalOccupied: return "goal_occupied";
    case PlanFailure::kNoPath: return "no_path";
    case PlanFailure::kCancelled: return "cancelled";
    case PlanFailure::kDeadlineExceeded: return "deadline_exceeded";
  }
  return "unknown";
}

absl::Status PlanFailureStatus(PlanFailure f, const std::string& message) {
  absl::Status s(CodeOf(f), message);
  s.SetPayload(kPayloadUrl, absl::Cord(std::string(PlanFailureName(f))));
  return s;
}

std::optional<PlanFailure> GetPlanFailure(const absl::Status& status) {
  if (status.ok()) return std::nullopt;
  const auto p = status.GetPayload(kPayloadUrl);
  if (p) {
    const std::string name(*p);
    for (PlanFailure f : kAll)
      if (name == std::string(PlanFailureName(f))) return f;
  }
  if (status.code() == absl::StatusCode::kCancelled) return PlanFailure::kCancelled;
  if (status.code() == absl::StatusCode::kDeadlineExceeded) return PlanFailure::kDeadlineExceeded;
  return std::nullopt;
}

}  // namespace digmap::plan
