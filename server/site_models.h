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
inline constexpr char kSurface[] = "surface";  // orthophoto surface classes, when uploaded
}  // namespace flight_layers

// Days since 1970-01-01 of an ISO 8601 time ("2026-04-01", "2026-04-01T10:30:00Z").
// INVALID_ARGUMENT when it does not start with a valid YYYY-MM-DD date.
[[nodiscard]] absl::StatusOr<double> CaptureTimeDays(const std::string& capture_time);

struct SiteModelParams {
  fuse::FusionParams fusion;
  fuse::RegionParams regions;
  reloc::NodeMapParams nodes;
  // Day grounds kept in memory per site for the next upload (the newest flights first),
  // at most this many and this many bytes; older ones are read from the store.
  int cached_day_grounds = 10;
  std::int64_t cached_day_ground_bytes = std::int64_t{1} << 30;
  // Buildings of the latest flight's orthophoto at least this large become "building"
  // landmarks of the sparse map [m^2].
  double min_building_area_m2 = 4.0;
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

  // A new flight's share of the model, computed while its commit runs (the expensive part:
  // fusion, semantic regions, sparse map, latest-flight layers). Move-only.
  struct PendingFlight {
    std::int64_t site_id = 0;
    int day_id = 0;  // provisional fusion day id (negative), until FinishFlight
    std::string capture_time;
    std::shared_ptr<LatestFlight> latest;  // null when the flight does not become the latest
    std::shared_ptr<const Layer> day_ground;
    std::shared_ptr<const fuse::SemanticMap> semantic;
    std::shared_ptr<const reloc::RelocMap> sparse_map;
  };

  // Fuses `data` (not yet committed) into the site's model under a provisional day id and
  // builds everything the next snapshot needs. The published snapshot is untouched; the
  // model's change is undone by AbortFlight. Calls for one site are serialized by the caller
  // (FlightService's site mutex), from PrepareFlight to Finish/AbortFlight.
  [[nodiscard]] absl::StatusOr<PendingFlight> PrepareFlight(const SiteSnapshot& previous,
                                                            const FlightData& data);
  // The commit failed: takes the prepared day out of the model again.
  void AbortFlight(const PendingFlight& pending);
  // After the commit of `pending`'s flight returned `flight`: the new snapshot (flights
  // listed from the store).
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> FinishFlight(
      PendingFlight pending, const SiteSnapshot& previous, Store& store,
      const FlightRecord& flight);
  // PrepareFlight + FinishFlight after the commit of `flight` with `data`.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> FlightAdded(
      const SiteSnapshot& previous, Store& store, const FlightRecord& flight,
      const FlightData& data);
  // After flight `flight_id` was deleted from the store.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> FlightRemoved(
      const SiteSnapshot& previous, Store& store, std::int64_t flight_id);
  // The latest flight `flight_id`'s surface layer replaced (its orthophoto re-classified by
  // a new surface model): a snapshot with it and fresh costmaps; the derived sparse map's
  // buildings follow. FAILED_PRECONDITION when that flight is no longer the latest.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> LatestSurfaceReplaced(
      const SiteSnapshot& previous, std::int64_t flight_id, Layer surface);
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
    struct CachedGround {
      std::string capture_time;
      std::shared_ptr<const Layer> layer;
    };
    std::map<std::int64_t, CachedGround> day_grounds;  // by flight id
    // The fusion day id of each flight (flights fused before their commit got a provisional
    // id; after a restart every day id is the flight id).
    std::map<std::int64_t, int> day_of_flight;
    int next_provisional_day = -1;
  };

  // What a snapshot derives from the fused map: semantic regions and the sparse map.
  struct Derived {
    std::shared_ptr<const fuse::SemanticMap> semantic;
    std::shared_ptr<const reloc::RelocMap> sparse_map;
  };
  // `latest`: the flight whose orthophoto's buildings become landmarks (null: none).
  [[nodiscard]] absl::StatusOr<Derived> Derive(const Model& model, const LatestFlight* latest,
                                               const CancelToken& cancel) const;
  // The snapshot of `site` from the model's state, `derived` and the store's flight list.
  [[nodiscard]] static absl::StatusOr<std::shared_ptr<const SiteSnapshot>> Assemble(
      const SiteRecord& site, const Model& model, Derived derived, Store& store);

  // Adds flight `flight`'s day ground and drops the oldest beyond the limits.
  void CacheDayGround(Model& model, const FlightRecord& flight,
                      std::shared_ptr<const Layer> ground) const;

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

// Height above ground of a flight's layers: the top surface ("max", else "elevation") minus
// "ground". NOT_FOUND when a layer is missing.
[[nodiscard]] absl::StatusOr<Layer> HeightAboveGround(const LayeredRaster& layers);

// LatestFlight from a committed flight's layers and detections.
[[nodiscard]] absl::StatusOr<std::shared_ptr<const LatestFlight>> MakeLatestFlight(
    std::int64_t flight_id, const LayeredRaster& layers, std::vector<Detection> detections);

}  // namespace digmap::server
