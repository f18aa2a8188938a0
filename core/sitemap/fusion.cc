// Fusing stored days.
#include "core/sitemap/fusion.h"

#include "core/common/status_macros.h"
#include "core/sitemap/capture_time.h"

namespace digmap::sitemap {

absl::Status AddFusionDay(fuse::FusedMap& map, const FusionDay& day,
                          const std::vector<Detection>& detections, const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(const double days, CaptureTimeDays(day.capture_time));
  return map.AddDay(day.id, days, detections, cancel);
}

absl::Status FuseDays(fuse::FusedMap& map, std::span<const FusionDay> days,
                      DetectionsOf detections_of, const CancelToken& cancel) {
  for (const FusionDay& day : days) {
    DIGMAP_ASSIGN_OR_RETURN(const std::vector<Detection> detections, detections_of(day));
    DIGMAP_RETURN_IF_ERROR(AddFusionDay(map, day, detections, cancel));
  }
  return absl::OkStatus();
}

absl::StatusOr<fuse::FusedMap> FuseDays(const SiteGrid& grid, const fuse::FusionParams& params,
                                        std::span<const FusionDay> days,
                                        DetectionsOf detections_of, const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(fuse::FusedMap map, fuse::FusedMap::Create(grid, params));
  DIGMAP_RETURN_IF_ERROR(FuseDays(map, days, detections_of, cancel));
  return map;
}

}  // namespace digmap::sitemap
