// CostmapCache.
#include "server/site_snapshot.h"

#include "core/plan/costmap.h"
#include "server/sync.h"

namespace digmap::server {

std::size_t CostmapCache::BytesOf(const plan::Costmap& costmap) {
  const auto& g = costmap.grid();
  const std::size_t padded = static_cast<std::size_t>(g.rows + 2) * (g.cols + 2);
  const std::size_t cells = static_cast<std::size_t>(g.rows) * g.cols;
  return padded * (sizeof(float) + sizeof(std::uint8_t)) +
         cells * (sizeof(float) + sizeof(std::int32_t));
}

absl::StatusOr<std::shared_ptr<const plan::Costmap>> CostmapCache::GetOrBuild(
    const std::string& key, const Builder& build) {
  MutexLock lock(&mu_);
  auto it = built_.find(key);
  if (it != built_.end()) {
    it->second.last_used = ++tick_;
    return it->second.costmap;
  }
  auto made = build();
  if (!made.ok()) return made.status();
  const std::size_t bytes = BytesOf(**made);
  // Drop the least recently used until the new one fits (it is kept even when it alone is
  // over the budget: the next query of the same key is the likely one).
  while (!built_.empty() && bytes_ + bytes > max_bytes_) {
    auto oldest = built_.begin();
    for (auto e = built_.begin(); e != built_.end(); ++e) {
      if (e->second.last_used < oldest->second.last_used) oldest = e;
    }
    bytes_ -= oldest->second.bytes;
    built_.erase(oldest);
  }
  built_[key] = Entry{*made, bytes, ++tick_};
  bytes_ += bytes;
  return *made;
}

std::size_t CostmapCache::bytes() const {
  MutexLock lock(&mu_);
  return bytes_;
}

std::size_t CostmapCache::size() const {
  MutexLock lock(&mu_);
  return built_.size();
}

}  // namespace digmap::server
