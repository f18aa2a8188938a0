// The in-memory model of one site that its snapshots are built from: the fused days, the
// latest flight's views, an imported node map and the newest day grounds. Changed only by
// SiteState under the site's lock (not thread-safe itself); every derivation is a core call
// (core/sitemap).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "core/common/cancel.h"
#include "core/fuse/fused_map.h"
#include "core/reloc/semantic_map.h"
#include "core/sitemap/latest_flight.h"
#include "core/sitemap/site_maps.h"
#include "server/site_snapshot.h"
#include "server/store/store.h"

namespace digmap::server {

struct SiteModelParams {
  fuse::FusionParams fusion;
  sitemap::SiteMapParams maps;
  // Day grounds kept in memory per site for the next upload (the newest flights first),
  // at most this many and this many bytes; older ones are read from the store.
  int cached_day_grounds = 10;
  std::int64_t cached_day_ground_bytes = std::int64_t{1} << 30;
};

class SiteModel {
 public:
  // The model of `site` from the store: every flight's detections fused (fusion day id =
  // flight id), the imported node map, the latest flight's views, the newest day grounds.
  // Errors of the store (DATA_LOSS naming the flight) and of the site's grid.
  [[nodiscard]] static absl::StatusOr<SiteModel> Load(const SiteRecord& site,
                                                      const std::vector<FlightRecord>& flights,
                                                      Store& store, const SiteModelParams& params,
                                                      const CancelToken& cancel = {});
  // An empty site's model.
  [[nodiscard]] static absl::StatusOr<SiteModel> Empty(const SiteRecord& site,
                                                       const SiteModelParams& params);

  // A new flight's share of the model, computed while its commit runs (the expensive part:
  // fusion, semantic regions, sparse map, latest-flight views). Move-only.
  struct PendingFlight {
    FlightRecord record;
    std::shared_ptr<const sitemap::LatestFlight> latest;  // null: not the newest flight
    std::shared_ptr<const Layer> day_ground;
    sitemap::SiteMaps maps;
  };
  // Fuses `data` (record.id reserved, not yet committed) and derives what the next
  // snapshot needs; the model keeps the day until AbortFlight. Errors of the derivations
  // (the model is then unchanged).
  [[nodiscard]] absl::StatusOr<PendingFlight> PrepareFlight(const FlightData& data);
  // The commit of `pending` failed: takes its day out again.
  void AbortFlight(const PendingFlight& pending);
  // The commit of `pending` succeeded: its state becomes the model's. Returns the new
  // snapshot (flights listed from the store).
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> FinishFlight(
      PendingFlight pending, Store& store);

  // After flight `flight_id` was deleted from the store.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> FlightRemoved(
      std::int64_t flight_id, Store& store);
  // The latest flight's surface classes replaced (re-classified by a new surface model):
  // the sparse map's buildings follow, costmaps are rebuilt. FAILED_PRECONDITION when
  // `flight_id` is no longer the latest.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> LatestSurfaceReplaced(
      std::int64_t flight_id, Layer surface, const SiteSnapshot& previous);
  // An imported node map replaces the derived one.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SparseMapImported(
      reloc::NodeMap nodes, const SiteSnapshot& previous);

  // The snapshot of the model as it is (flights listed from the store).
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> Snapshot(Store& store) const;

 private:
  struct CachedGround {
    std::string capture_time;
    std::shared_ptr<const Layer> layer;
  };
  SiteModel(SiteRecord site, fuse::FusedMap fused, const SiteModelParams& params)
      : site_(std::move(site)), params_(params), fused_(std::move(fused)) {}

  // Adds flight `flight`'s day ground and drops the oldest beyond the limits.
  void CacheDayGround(const FlightRecord& flight, std::shared_ptr<const Layer> ground);
  // The latest flight's views from the store (none when the site has no flight).
  [[nodiscard]] absl::Status LoadLatest(Store& store, const std::vector<FlightRecord>& flights);
  // A snapshot of the model with `maps`.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> Assemble(
      sitemap::SiteMaps maps, Store& store) const;

  SiteRecord site_;
  SiteModelParams params_;
  fuse::FusedMap fused_;  // day id = flight id
  std::shared_ptr<const sitemap::LatestFlight> latest_;
  std::string latest_time_;  // capture time of latest_
  std::optional<reloc::NodeMap> imported_nodes_;
  std::map<std::int64_t, CachedGround> day_grounds_;  // by flight id
};

}  // namespace digmap::server
