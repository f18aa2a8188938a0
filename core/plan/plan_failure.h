// Typed planning failures carried as absl::Status payloads (nav2-style failure kinds).
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace digmap::plan {

enum class PlanFailure {
  kStartOutside,      // OUT_OF_RANGE
  kGoalOutside,       // OUT_OF_RANGE
  kStartOccupied,     // FAILED_PRECONDITION (lethal: object, too steep, or too close to one)
  kGoalOccupied,      // FAILED_PRECONDITION
  kNoPath,            // NOT_FOUND
  kCancelled,         // CANCELLED
  kDeadlineExceeded,  // DEADLINE_EXCEEDED
};

// Stable snake_case name ("start_occupied").
[[nodiscard]] std::string_view PlanFailureName(PlanFailure f);

// A status with the code listed above, `message`, and the failure kind as a payload.
[[nodiscard]] absl::Status PlanFailureStatus(PlanFailure f, const std::string& message);

// The failure kind of a status made by PlanFailureStatus (or a plain CANCELLED /
// DEADLINE_EXCEEDED status); nullopt otherwise.
[[nodiscard]] std::optional<PlanFailure> GetPlanFailure(const absl::Status& status);

}  // namespace digmap::plan
