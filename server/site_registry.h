// The in-memory read state of every site: immutable snapshots swapped atomically after each
// committed change, so queries never wait for an ingest. Thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/layer.h"
#include "core/objects/detection.h"
#include "core/reloc/node_index.h"
#include "server/store/store.h"

namespace digmap::plan {
class Costmap;
}

namespace digmap::server {

// What the newest flight of a site says about free space (for parking and paths).
struct LatestFlight {
  std::int64_t flight_id = 0;
  Layer height_above_ground;  // [m]; object cells are >= 0.5 m
  Layer slope_deg;            // ground inclination [deg]
  Layer elevation;            // top surface [m], for rendering
  // From the orthophoto, when the flight had one (else empty): surface class per cell
  // (pipeline::SurfaceClassNames(); NaN unknown).
  Layer surface;
  std::vector<Detection> detections;
};

// Costmaps per vehicle profile, built on first use and shared by later queries of the same
// snapshot. Thread-safe.
class CostmapCache {
 public:
  using Builder = std::function<absl::StatusOr<std::shared_ptr<const plan::Costmap>>()>;
  // The cached costmap for `key`, building it with `build` when missing (one build per key).
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const plan::Costmap>> GetOrBuild(
      const std::string& key, const Builder& build);

 private:
  std::mutex mu_;
  std::map<std::string, std::shared_ptr<const plan::Costmap>> built_ ABSL_GUARDED_BY(mu_);
};

// Day grounds of recent flights by flight id, kept in memory for the next upload's
// multi-day ground check (read-only once published).
using DayGroundCache = std::map<std::int64_t, std::shared_ptr<const Layer>>;

// What queries of one site read. Never mutated after it is published (the costmap cache
// only memoizes).
struct SiteSnapshot {
  SiteRecord site;
  std::vector<FlightRecord> flights;                  // ordered by capture time, then id
  std::shared_ptr<const fuse::SemanticMap> semantic;  // null until the first flight
  std::shared_ptr<const LatestFlight> latest;         // null until the first flight
  std::shared_ptr<const reloc::RelocMap> sparse_map;  // null when there are no nodes
  bool sparse_map_imported = false;
  // The day grounds of the newest flights (a subset of `flights`; the others are in the
  // store). Never null.
  std::shared_ptr<const DayGroundCache> day_grounds = std::make_shared<const DayGroundCache>();
  std::shared_ptr<CostmapCache> costmaps = std::make_shared<CostmapCache>();
};

class SiteRegistry {
 public:
  // nullptr for an unknown site.
  [[nodiscard]] std::shared_ptr<const SiteSnapshot> Get(std::int64_t site_id) const;
  [[nodiscard]] std::vector<std::shared_ptr<const SiteSnapshot>> All() const;
  // Publishes (replaces) the snapshot of snapshot->site.id.
  void Publish(std::shared_ptr<const SiteSnapshot> snapshot);
  void Remove(std::int64_t site_id);

  // Rebuilds every snapshot's records from the store (sites and flights only; SiteModels
  // adds the derived state).
  [[nodiscard]] absl::Status LoadAll(Store& store);

 private:
  mutable std::mutex mu_;
  std::map<std::int64_t, std::shared_ptr<const SiteSnapshot>> sites_ ABSL_GUARDED_BY(mu_);
};

}  // namespace digmap::server
