// CostmapCache.
#include "server/site_snapshot.h"

#include "server/sync.h"

namespace digmap::server {

absl::StatusOr<std::shared_ptr<const plan::Costmap>> CostmapCache::GetOrBuild(
    const std::string& key, const Builder& build) {
  MutexLock lock(&mu_);
  auto it = built_.find(key);
  if (it != built_.end()) return it->second;
  auto made = build();
  if (!made.ok()) return made.status();
  built_[key] = *made;
  return *made;
}

}  // namespace digmap::server
