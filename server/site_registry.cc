// SiteRegistry.
#include "server/site_registry.h"

namespace digmap::server {

absl::StatusOr<std::shared_ptr<const plan::Costmap>> CostmapCache::GetOrBuild(
    const std::string& key, const Builder& build) {
  std::lock_guard lock(mu_);
  auto it = built_.find(key);
  if (it != built_.end()) return it->second;
  auto made = build();
  if (!made.ok()) return made.status();
  built_[key] = *made;
  return *made;
}

std::shared_ptr<const SiteSnapshot> SiteRegistry::Get(std::int64_t site_id) const {
  std::lock_guard lock(mu_);
  auto it = sites_.find(site_id);
  return it == sites_.end() ? nullptr : it->second;
}

std::vector<std::shared_ptr<const SiteSnapshot>> SiteRegistry::All() const {
  std::lock_guard lock(mu_);
  std::vector<std::shared_ptr<const SiteSnapshot>> out;
  out.reserve(sites_.size());
  for (const auto& [_, s] : sites_) out.push_back(s);
  return out;
}

void SiteRegistry::Publish(std::shared_ptr<const SiteSnapshot> snapshot) {
  std::lock_guard lock(mu_);
  sites_[snapshot->site.id] = std::move(snapshot);
}

void SiteRegistry::Remove(std::int64_t site_id) {
  std::lock_guard lock(mu_);
  sites_.erase(site_id);
}

absl::Status SiteRegistry::LoadAll(Store& store) {
  auto sites = store.ListSites();
  if (!sites.ok()) return sites.status();
  std::map<std::int64_t, std::shared_ptr<const SiteSnapshot>> loaded;
  for (auto& site : *sites) {
    auto snap = std::make_shared<SiteSnapshot>();
    auto flights = store.ListFlights(site.id);
    if (!flights.ok()) return flights.status();
    snap->site = std::move(site);
    snap->flights = std::move(*flights);
    loaded[snap->site.id] = std::move(snap);
  }
  std::lock_guard lock(mu_);
  sites_ = std::move(loaded);
  return absl::OkStatus();
}

}  // namespace digmap::server
