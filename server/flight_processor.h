// Turns an uploaded flight's bytes into everything the store keeps for it (decoded layers,
// ground, detections), by running the core perception pipeline.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/common/input_format.h"
#include "server/site_snapshot.h"
#include "server/store/store.h"

namespace digmap::server {

struct UploadedFlight {
  InputFormat format = InputFormat::kGeoTiff;
  std::string capture_time;  // ISO 8601
  std::string content_hash;  // hex SHA-256 over main file + orthophoto
  std::string crs;           // of the main file's coordinates when it names none ("" = none)
  std::vector<std::uint8_t> bytes;
  std::vector<std::uint8_t> ortho;  // optional RGB GeoTIFF
};

// stage: a v1::Stage value; fraction in [0, 1] of the whole upload.
using ProgressFn = std::function<void(int stage, double fraction, const std::string& message)>;

class FlightProcessor {
 public:
  virtual ~FlightProcessor() = default;
  // INVALID_ARGUMENT for undecodable input (with the reason), CANCELLED/DEADLINE_EXCEEDED
  // from `cancel`. The result's record has site, time, hash and format filled in (its id
  // is left 0). Called with the site's lock held (SiteState), so `site` is the newest.
  [[nodiscard]] virtual absl::StatusOr<FlightData> Process(const SiteSnapshot& site,
                                                           const UploadedFlight& flight,
                                                           const CancelToken& cancel,
                                                           const ProgressFn& progress) = 0;
};

}  // namespace digmap::server
