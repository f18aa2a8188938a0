// One site's model: loading, the add-flight steps, deletions and replacements.
#include "server/site_model.h"

#include <algorithm>
#include <tuple>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/reloc/map_file.h"
#include "core/sitemap/fusion.h"

namespace digmap::server {
namespace {

std::vector<sitemap::FusionDay> FusionDays(const std::vector<FlightRecord>& flights) {
  std::vector<sitemap::FusionDay> days;
  days.reserve(flights.size());
  for (const auto& f : flights) days.push_back({fuse::DayId{f.id}, f.capture_time});
  return days;
}

}  // namespace

absl::StatusOr<SiteModel> SiteModel::Empty(const SiteRecord& site, const SiteModelParams& params) {
  auto fused = fuse::FusedMap::Create(site.grid, params.fusion);
  if (!fused.ok()) {
    return absl::DataLossError(
        absl::StrCat("site ", site.id, ": stored grid: ", fused.status().message()));
  }
  return SiteModel(site, std::move(*fused), params);
}

absl::StatusOr<SiteModel> SiteModel::Load(const SiteRecord& site,
                                          const std::vector<FlightRecord>& flights, Store& store,
                                          const SiteModelParams& params,
                                          const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(SiteModel model, Empty(site, params));
  const std::vector<sitemap::FusionDay> days = FusionDays(flights);
  DIGMAP_RETURN_IF_ERROR(sitemap::FuseDays(
      model.fused_, days,
      [&](const sitemap::FusionDay& day) { return store.LoadDetections(day.id.value); }, cancel));
  DIGMAP_ASSIGN_OR_RETURN(auto imported, store.LoadSparseMap(site.id));
  if (imported) {
    auto nodes = reloc::ImportMapText(*imported);
    if (!nodes.ok()) {
      return absl::DataLossError(
          absl::StrCat("site ", site.id, ": stored sparse map: ", nodes.status().message()));
    }
    model.imported_nodes_ = std::move(*nodes);
  }
  DIGMAP_RETURN_IF_ERROR(model.LoadLatest(store, flights));
  // The newest day grounds, for the next upload (flights are ordered by capture time).
  std::int64_t cached_bytes = 0;
  for (auto it = flights.rbegin(); it != flights.rend() && static_cast<int>(model.day_grounds_.size()) <
                                                                 params.cached_day_grounds;
       ++it) {
    cached_bytes += site.grid.num_cells() * static_cast<std::int64_t>(sizeof(float));
    if (cached_bytes > params.cached_day_ground_bytes) break;
    auto stored = store.LoadLayers(it->id, {std::string(layers::kDayGround)});
    if (absl::IsNotFound(stored.status())) continue;  // a flight stored without one
    if (!stored.ok()) return stored.status();
    model.CacheDayGround(
        *it, std::make_shared<const Layer>(std::move(stored->at(layers::kDayGround))));
  }
  return model;
}

absl::Status SiteModel::LoadLatest(Store& store, const std::vector<FlightRecord>& flights) {
  latest_.reset();
  latest_time_.clear();
  if (flights.empty()) return absl::OkStatus();
  const FlightRecord& newest = flights.back();
  DIGMAP_ASSIGN_OR_RETURN(auto stored, store.LoadLayers(newest.id, {}));
  DIGMAP_ASSIGN_OR_RETURN(auto detections, store.LoadDetections(newest.id));
  auto latest = sitemap::MakeLatestFlight(newest.id, stored, std::move(detections));
  if (!latest.ok()) {
    return absl::DataLossError(
        absl::StrCat("flight ", newest.id, ": stored layers: ", latest.status().message()));
  }
  latest_ = std::make_shared<const sitemap::LatestFlight>(std::move(*latest));
  latest_time_ = newest.capture_time;
  return absl::OkStatus();
}

void SiteModel::CacheDayGround(const FlightRecord& flight, std::shared_ptr<const Layer> ground) {
  day_grounds_[flight.id] = {flight.capture_time, std::move(ground)};
  // Keep the newest (capture time, id) first, within the count and byte limits.
  std::vector<std::tuple<std::string, std::int64_t, std::int64_t>> order;  // time, id, bytes
  for (const auto& [id, g] : day_grounds_) {
    order.emplace_back(g.capture_time, id,
                       static_cast<std::int64_t>(g.layer->size() * sizeof(float)));
  }
  std::sort(order.begin(), order.end(), [](const auto& a, const auto& b) {
    return std::tie(std::get<0>(a), std::get<1>(a)) > std::tie(std::get<0>(b), std::get<1>(b));
  });
  std::int64_t bytes = 0;
  for (std::size_t i = 0; i < order.size(); ++i) {
    bytes += std::get<2>(order[i]);
    if (static_cast<int>(i) >= params_.cached_day_grounds ||
        bytes > params_.cached_day_ground_bytes) {
      day_grounds_.erase(std::get<1>(order[i]));
    }
  }
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModel::Assemble(sitemap::SiteMaps maps,
                                                                        Store& store) const {
  auto snap = std::make_shared<SiteSnapshot>();
  snap->site = site_;
  DIGMAP_ASSIGN_OR_RETURN(snap->flights, store.ListFlights(site_.id));
  snap->latest = latest_;
  auto grounds = std::make_shared<DayGroundCache>();
  for (const auto& [id, g] : day_grounds_) (*grounds)[id] = g.layer;
  snap->day_grounds = std::move(grounds);
  snap->semantic = std::move(maps.semantic);
  snap->sparse_map = std::move(maps.sparse_map);
  snap->sparse_map_imported = imported_nodes_.has_value();
  return std::shared_ptr<const SiteSnapshot>(std::move(snap));
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModel::Snapshot(Store& store) const {
  DIGMAP_ASSIGN_OR_RETURN(
      auto maps,
      sitemap::DeriveSiteMaps(fused_, latest_ ? &latest_->surface : nullptr,
                              imported_nodes_ ? &*imported_nodes_ : nullptr, params_.maps));
  return Assemble(std::move(maps), store);
}

absl::StatusOr<SiteModel::PendingFlight> SiteModel::PrepareFlight(const FlightData& data) {
  PendingFlight pending;
  pending.record = data.record;
  const fuse::DayId day{data.record.id};
  DIGMAP_RETURN_IF_ERROR(sitemap::AddFusionDay(
      fused_, {day, data.record.capture_time}, data.detections));
  auto rest = [&]() -> absl::Status {
    if (!latest_ || data.record.capture_time >= latest_time_) {
      DIGMAP_ASSIGN_OR_RETURN(auto latest, sitemap::MakeLatestFlight(data.record.id, data.layers,
                                                                     data.detections));
      pending.latest = std::make_shared<const sitemap::LatestFlight>(std::move(latest));
    }
    if (auto ground = data.layers.Get(layers::kDayGround); ground.ok()) {
      pending.day_ground = std::make_shared<const Layer>(**ground);
    }
    const sitemap::LatestFlight* latest = pending.latest ? pending.latest.get() : latest_.get();
    DIGMAP_ASSIGN_OR_RETURN(
        pending.maps,
        sitemap::DeriveSiteMaps(fused_, latest ? &latest->surface : nullptr,
                                imported_nodes_ ? &*imported_nodes_ : nullptr, params_.maps));
    return absl::OkStatus();
  };
  if (auto st = rest(); !st.ok()) {
    AbortFlight(pending);
    return st;
  }
  return pending;
}

void SiteModel::AbortFlight(const PendingFlight& pending) {
  (void)fused_.RemoveDay(fuse::DayId{pending.record.id});
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModel::FinishFlight(PendingFlight pending,
                                                                            Store& store) {
  if (pending.latest) {
    latest_ = std::move(pending.latest);
    latest_time_ = pending.record.capture_time;
  }
  if (pending.day_ground) CacheDayGround(pending.record, std::move(pending.day_ground));
  return Assemble(std::move(pending.maps), store);
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModel::FlightRemoved(
    std::int64_t flight_id, Store& store) {
  auto st = fused_.RemoveDay(fuse::DayId{flight_id});
  if (!st.ok() && !absl::IsNotFound(st)) return st;
  day_grounds_.erase(flight_id);
  if (latest_ && latest_->flight_id == flight_id) {
    DIGMAP_ASSIGN_OR_RETURN(auto flights, store.ListFlights(site_.id));
    DIGMAP_RETURN_IF_ERROR(LoadLatest(store, flights));
  }
  return Snapshot(store);
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModel::LatestSurfaceReplaced(
    std::int64_t flight_id, Layer surface, const SiteSnapshot& previous) {
  if (!latest_ || latest_->flight_id != flight_id) {
    return absl::FailedPreconditionError(
        absl::StrCat("flight ", flight_id, " is no longer the latest of site ", site_.id));
  }
  auto latest = std::make_shared<sitemap::LatestFlight>(*latest_);
  latest->surface = std::move(surface);
  auto snap = std::make_shared<SiteSnapshot>(previous);
  if (!imported_nodes_) {
    DIGMAP_ASSIGN_OR_RETURN(snap->sparse_map,
                            sitemap::DeriveSparseMap(site_.grid, previous.semantic.get(),
                                                     &latest->surface, nullptr, params_.maps));
  }
  latest_ = latest;
  snap->latest = std::move(latest);
  snap->costmaps = std::make_shared<CostmapCache>();  // roads changed
  return std::shared_ptr<const SiteSnapshot>(std::move(snap));
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModel::SparseMapImported(
    reloc::NodeMap nodes, const SiteSnapshot& previous) {
  DIGMAP_ASSIGN_OR_RETURN(auto sparse, sitemap::DeriveSparseMap(site_.grid, nullptr, nullptr,
                                                                &nodes, params_.maps));
  imported_nodes_ = std::move(nodes);
  auto snap = std::make_shared<SiteSnapshot>(previous);
  snap->sparse_map = std::move(sparse);
  snap->sparse_map_imported = true;
  return std::shared_ptr<const SiteSnapshot>(std::move(snap));
}

}  // namespace digmap::server
