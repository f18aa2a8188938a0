// The time of a flight on the fusion's day axis, from the operator's ISO 8601 capture time.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace digmap::sitemap {

// Days since 1970-01-01 of an ISO 8601 time ("2026-04-01", "2026-04-01T10:30:00Z"; a time
// of day after 'T' or ' ' adds its fraction of a day, a zone suffix is ignored).
// INVALID_ARGUMENT when it does not start with a valid YYYY-MM-DD date of the years
// 1900-3000.
[[nodiscard]] absl::StatusOr<double> CaptureTimeDays(const std::string& capture_time);

}  // namespace digmap::sitemap
