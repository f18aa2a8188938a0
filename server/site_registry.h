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
#include "server/store/store.h"

namespace digmap::server {

// What queries of one site read. Never mutated after it is published.
struct SiteSnapshot {
  SiteRecord site;
  std::vector<FlightRecord> flights;  // ordered by capture time, then id
};

class SiteRegistry {
 public:
  // nullptr for an unknown site.
  [[nodiscard]] std::shared_ptr<const SiteSnapshot> Get(std::int64_t site_id) const;
  [[nodiscard]] std::vector<std::shared_ptr<const SiteSnapshot>> All() const;
  // Publishes (replaces) the snapshot of snapshot->site.id.
  void Publish(std::shared_ptr<const SiteSnapshot> snapshot);
  void Remove(std::int64_t site_id);

  // Rebuilds every snapshot from the store (at start-up).
  [[nodiscard]] absl::Status LoadAll(Store& store);

 private:
  mutable std::mutex mu_;
  std::map<std::int64_t, std::shared_ptr<const SiteSnapshot>> sites_ ABSL_GUARDED_BY(mu_);
};

}  // namespace digmap::server
