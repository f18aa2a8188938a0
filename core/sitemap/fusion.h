// Fusing a site's stored days: the one loop that turns (day, capture time, detections) into
// a fused map, for start-up and for maps fused anew with other options.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "absl/functional/function_ref.h"
#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/fuse/fused_map.h"
#include "core/objects/detection.h"

namespace digmap::sitemap {

// One day to fuse: its id and the operator's ISO 8601 capture time.
struct FusionDay {
  fuse::DayId id;
  std::string capture_time;
};

// Reads the detections of one day (the caller's store): errors pass through unchanged, so
// they should name the day.
using DetectionsOf =
    absl::FunctionRef<absl::StatusOr<std::vector<Detection>>(const FusionDay& day)>;

// Adds day `day` with `detections` to `map` at its capture time (CaptureTimeDays).
// INVALID_ARGUMENT for a bad capture time; errors of FusedMap::AddDay.
[[nodiscard]] absl::Status AddFusionDay(fuse::FusedMap& map, const FusionDay& day,
                                        const std::vector<Detection>& detections,
                                        const CancelToken& cancel = {});

// Adds every day of `days` to `map`, reading its detections with `detections_of`. Stops at
// the first error (the days added so far stay in `map`).
[[nodiscard]] absl::Status FuseDays(fuse::FusedMap& map, std::span<const FusionDay> days,
                                    DetectionsOf detections_of, const CancelToken& cancel = {});

// A new fused map of `grid` with `params` over `days` (FusedMap::Create, then FuseDays).
[[nodiscard]] absl::StatusOr<fuse::FusedMap> FuseDays(const SiteGrid& grid,
                                                      const fuse::FusionParams& params,
                                                      std::span<const FusionDay> days,
                                                      DetectionsOf detections_of,
                                                      const CancelToken& cancel = {});

}  // namespace digmap::sitemap
