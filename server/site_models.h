// The derived, incrementally updated state of every site (fused potential fields, latest
// flight obstacles, sparse node map) and the snapshots built from it.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/fuse/fused_map.h"
#include "core/reloc/semantic_map.h"
#include "server/site_registry.h"
#include "server/store/store.h"

namespace digmap::server {

// Layer names the flight processor stores besides the DEM's, and the models read (height
// above ground is derived: top surface - ground).
namespace flight_layers {
inline constexpr char kDayGround[] = "day_ground";
inline constexpr char kGround[] = "ground";
}  // namespace flight_layers

// Days since 1970-01-01 of an ISO 8601 time ("2026-04-01", "2026-04-01T10:30:00Z").
// INVALID_ARGUMENT when it does not start with a valid YYYY-MM-DD date.
[[nodiscard]] absl::StatusOr<double> CaptureTimeDays(const std::string& capture_time);

struct SiteModelParams {
  fuse::FusionParams fusion;
  fuse::RegionParams regions;
  reloc::NodeMapParams nodes;
};

// All sites' models. Each site's model is changed only by the ingest path, which serializes
// changes per site (FlightService's site mutex); the map itself is guarded here.
class SiteModels {
 public:
  explicit SiteModels(SiteModelParams params = {}) : params_(params) {}

  // Loads every site's model from the store and publishes the snapshots (start-up).
  [[nodiscard]] absl::Status LoadAll(Store& store, SiteRegistry& registry,
                                     const CancelToken& cancel = {});
  // A new empty site.
  [[nodiscard]] absl::Status AddSite(const SiteRecord& site);
  void RemoveSite(std::int64_t site_id);

  // After `flight` was committed with `data`: fuse its detections, maybe make it the latest,
  // and return the new snapshot (built from `previous`'s records and the store's flights).
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> FlightAdded(
      const SiteSnapshot& previous, Store& store, const FlightRecord& flight,
      const FlightData& data);
  // After flight `flight_id` was deleted from the store.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> FlightRemoved(
      const SiteSnapshot& previous, Store& store, std::int64_t flight_id);
  // Replaces the node map built from the semantic regions by an imported one.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SparseMapImported(
      const SiteSnapshot& previous, reloc::NodeMap map);

  [[nodiscard]] const SiteModelParams& params() const { return params_; }

 private:
  struct Model {
    explicit Model(fuse::FusedMap f) : fused(std::move(f)) {}
    fuse::FusedMap fused;
    std::shared_ptr<const LatestFlight> latest;
    std::string latest_time;  // capture time of `latest`
    std::optional<reloc::NodeMap> imported_nodes;
  };

  [[nodiscard]] Model* Find(std::int64_t site_id);
  // A snapshot from the model and the store's flight list.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> Build(
      const SiteRecord& site, Model& model, Store& store, const CancelToken& cancel);
  // Loads the layers of `flight_id` from the store into a LatestFlight.
  [[nodiscard]] static absl::StatusOr<std::shared_ptr<const LatestFlight>> LoadLatest(
      Store& store, const FlightRecord& flight);

  SiteModelParams params_;
  std::mutex mu_;
  std::map<std::int64_t, std::unique_ptr<Model>> models_ ABSL_GUARDED_BY(mu_);
};

// LatestFlight from a committed flight's layers and detections.
[[nodiscard]] absl::StatusOr<std::shared_ptr<const LatestFlight>> MakeLatestFlight(
    std::int64_t flight_id, const LayeredRaster& layers, std::vector<Detection> detections);

}  // namespace digmap::server
