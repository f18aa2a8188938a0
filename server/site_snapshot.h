// What queries of one site read: an immutable snapshot, swapped atomically by SiteState
// after each committed change, so queries never wait for an ingest.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/fuse/semantic_regions.h"
#include "core/grid/layer.h"
#include "core/reloc/node_index.h"
#include "core/sitemap/latest_flight.h"
#include "server/store/store.h"

namespace digmap::plan {
class Costmap;
}

namespace digmap::server {

// Default byte budget of one snapshot's costmap cache: two costmaps of the largest common
// site (16.8M cells, ~13 bytes a cell), many of small ones.
inline constexpr std::size_t kDefaultCostmapCacheBytes = std::size_t{512} << 20;

// Costmaps per vehicle profile, built on first use and shared by later queries of the same
// snapshot, within a byte budget: the least recently used ones are dropped first (a query
// still holding one keeps it alive). So many distinct weights or profiles cost time, not
// unbounded memory. Thread-safe.
class CostmapCache {
 public:
  using Builder = std::function<absl::StatusOr<std::shared_ptr<const plan::Costmap>>()>;
  explicit CostmapCache(std::size_t max_bytes = kDefaultCostmapCacheBytes)
      : max_bytes_(max_bytes) {}
  // The cached costmap for `key`, building it with `build` when missing (one build at a
  // time; concurrent callers of one key wait for it).
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const plan::Costmap>> GetOrBuild(
      const std::string& key, const Builder& build) ABSL_LOCKS_EXCLUDED(mu_);
  [[nodiscard]] std::size_t bytes() const ABSL_LOCKS_EXCLUDED(mu_);
  [[nodiscard]] std::size_t size() const ABSL_LOCKS_EXCLUDED(mu_);

  // The memory a costmap holds [bytes] (its padded and per-cell arrays).
  [[nodiscard]] static std::size_t BytesOf(const plan::Costmap& costmap);

 private:
  struct Entry {
    std::shared_ptr<const plan::Costmap> costmap;
    std::size_t bytes = 0;
    std::uint64_t last_used = 0;
  };
  const std::size_t max_bytes_;
  mutable absl::Mutex mu_;
  std::map<std::string, Entry> built_ ABSL_GUARDED_BY(mu_);
  std::size_t bytes_ ABSL_GUARDED_BY(mu_) = 0;
  std::uint64_t tick_ ABSL_GUARDED_BY(mu_) = 0;
};

// Day grounds of recent flights by flight id, kept in memory for the next upload's
// multi-day ground check (read-only once published).
using DayGroundCache = std::map<std::int64_t, std::shared_ptr<const Layer>>;

// Never mutated after it is published (the costmap cache only memoizes).
struct SiteSnapshot {
  SiteRecord site;
  std::vector<FlightRecord> flights;                  // ordered by capture time, then id
  std::shared_ptr<const fuse::SemanticMap> semantic;  // null until the first flight
  std::shared_ptr<const sitemap::LatestFlight> latest;  // null until the first flight
  std::shared_ptr<const reloc::RelocMap> sparse_map;  // null when there are no nodes
  bool sparse_map_imported = false;
  // The day grounds of the newest flights (a subset of `flights`; the others are in the
  // store). Never null.
  std::shared_ptr<const DayGroundCache> day_grounds = std::make_shared<const DayGroundCache>();
  std::shared_ptr<CostmapCache> costmaps = std::make_shared<CostmapCache>();
};

}  // namespace digmap::server
