// SiteModels: incremental fusion per site and snapshot construction.
#include "server/site_models.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/pipeline/surface_training.h"
#include "core/plan/costmap.h"
#include "core/reloc/map_file.h"

namespace digmap::server {

absl::StatusOr<double> CaptureTimeDays(const std::string& t) {
  int y = 0, mo = 0, d = 0, h = 0, mi = 0;
  double s = 0;
  if (t.size() < 10 || std::sscanf(t.c_str(), "%4d-%2d-%2d", &y, &mo, &d) != 3 || t[4] != '-' ||
      t[7] != '-') {
    return absl::InvalidArgumentError(
        absl::StrCat("capture_time '", t, "' does not start with an ISO date YYYY-MM-DD"));
  }
  const std::chrono::year_month_day ymd{std::chrono::year(y), std::chrono::month(mo),
                                        std::chrono::day(d)};
  if (!ymd.ok() || y < 1900 || y > 3000) {
    return absl::InvalidArgumentError(absl::StrCat("capture_time '", t, "' is not a valid date"));
  }
  if (t.size() > 11 && (t[10] == 'T' || t[10] == ' ')) {
    (void)std::sscanf(t.c_str() + 11, "%2d:%2d:%lf", &h, &mi, &s);
  }
  const double days = std::chrono::sys_days(ymd).time_since_epoch().count();
  return days + (h + mi / 60.0 + s / 3600.0) / 24.0;
}

namespace {

absl::StatusOr<std::shared_ptr<LatestFlight>> MakeLatest(std::int64_t flight_id,
                                                         const LayeredRaster& layers,
                                                         std::vector<Detection> detections) {
  auto latest = std::make_shared<LatestFlight>();
  latest->flight_id = flight_id;
  DIGMAP_ASSIGN_OR_RETURN(const Layer* ground, layers.Get(flight_layers::kGround));
  DIGMAP_ASSIGN_OR_RETURN(const Layer* surface,
                          layers.Get(layers.Has("max") ? "max" : "elevation"));
  latest->elevation = *surface;
  DIGMAP_ASSIGN_OR_RETURN(latest->height_above_ground, HeightAboveGround(layers));
  latest->slope_deg = plan::SmoothedSlopeDegrees(*ground, layers.grid().cell_size);
  if (auto surface_layer = layers.Get(flight_layers::kSurface); surface_layer.ok()) {
    latest->surface = **surface_layer;
  }
  latest->detections = std::move(detections);
  return latest;
}

}  // namespace

absl::StatusOr<Layer> HeightAboveGround(const LayeredRaster& layers) {
  DIGMAP_ASSIGN_OR_RETURN(const Layer* ground, layers.Get(flight_layers::kGround));
  DIGMAP_ASSIGN_OR_RETURN(const Layer* top, layers.Get(layers.Has("max") ? "max" : "elevation"));
  // Not stored: derivable, and a sixth of the bytes of a flight.
  Layer hag(ground->rows(), ground->cols());
  for (std::int64_t i = 0; i < ground->size(); ++i)
    hag.data()[i] = top->data()[i] - ground->data()[i];
  return hag;
}

absl::StatusOr<std::shared_ptr<const LatestFlight>> MakeLatestFlight(
    std::int64_t flight_id, const LayeredRaster& layers, std::vector<Detection> detections) {
  DIGMAP_ASSIGN_OR_RETURN(auto latest, MakeLatest(flight_id, layers, std::move(detections)));
  return std::shared_ptr<const LatestFlight>(std::move(latest));
}

SiteModels::Model* SiteModels::Find(std::int64_t site_id) {
  std::lock_guard lock(mu_);
  auto it = models_.find(site_id);
  return it == models_.end() ? nullptr : it->second.get();
}

absl::Status SiteModels::AddSite(const SiteRecord& site) {
  DIGMAP_ASSIGN_OR_RETURN(auto fused, fuse::FusedMap::Create(site.grid, params_.fusion));
  std::lock_guard lock(mu_);
  models_[site.id] = std::make_unique<Model>(std::move(fused));
  return absl::OkStatus();
}

void SiteModels::RemoveSite(std::int64_t site_id) {
  std::lock_guard lock(mu_);
  models_.erase(site_id);
}

absl::StatusOr<std::shared_ptr<const LatestFlight>> SiteModels::LoadLatest(
    Store& store, const FlightRecord& flight) {
  DIGMAP_ASSIGN_OR_RETURN(auto layers, store.LoadLayers(flight.id, {}));
  DIGMAP_ASSIGN_OR_RETURN(auto detections, store.LoadDetections(flight.id));
  return MakeLatestFlight(flight.id, layers, std::move(detections));
}

void SiteModels::CacheDayGround(Model& model, const FlightRecord& flight,
                                std::shared_ptr<const Layer> ground) const {
  model.day_grounds[flight.id] = {flight.capture_time, std::move(ground)};
  // Keep the newest (capture time, id) first, within the count and byte limits.
  std::vector<std::tuple<std::string, std::int64_t, std::int64_t>> order;  // time, id, bytes
  for (const auto& [id, g] : model.day_grounds) {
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
      model.day_grounds.erase(std::get<1>(order[i]));
    }
  }
}

absl::Status SiteModels::LoadAll(Store& store, SiteRegistry& registry, const CancelToken& cancel) {
  for (const auto& snap : registry.All()) {
    const SiteRecord& site = snap->site;
    DIGMAP_RETURN_IF_ERROR(AddSite(site));
    Model* model = Find(site.id);
    for (const auto& f : snap->flights) {
      DIGMAP_ASSIGN_OR_RETURN(const double days, CaptureTimeDays(f.capture_time));
      DIGMAP_ASSIGN_OR_RETURN(auto detections, store.LoadDetections(f.id));
      DIGMAP_RETURN_IF_ERROR(model->fused.AddDay(static_cast<int>(f.id), days, detections, cancel));
      model->day_of_flight[f.id] = static_cast<int>(f.id);
    }
    DIGMAP_ASSIGN_OR_RETURN(auto imported, store.LoadSparseMap(site.id));
    if (imported) {
      auto nodes = reloc::ImportMapText(*imported);
      if (!nodes.ok()) {
        return absl::DataLossError(
            absl::StrCat("site ", site.id, ": stored sparse map: ", nodes.status().message()));
      }
      model->imported_nodes = std::move(*nodes);
    }
    if (!snap->flights.empty()) {
      DIGMAP_ASSIGN_OR_RETURN(model->latest, LoadLatest(store, snap->flights.back()));
      model->latest_time = snap->flights.back().capture_time;
    }
    // The newest day grounds, for the next upload (flights are ordered by capture time).
    std::int64_t cached_bytes = 0;
    for (auto it = snap->flights.rbegin();
         it != snap->flights.rend() &&
         static_cast<int>(model->day_grounds.size()) < params_.cached_day_grounds;
         ++it) {
      cached_bytes += site.grid.num_cells() * static_cast<std::int64_t>(sizeof(float));
      if (cached_bytes > params_.cached_day_ground_bytes) break;
      auto layers = store.LoadLayers(it->id, {flight_layers::kDayGround});
      if (absl::IsNotFound(layers.status())) continue;  // a flight stored without one
      if (!layers.ok()) return layers.status();
      CacheDayGround(
          *model, *it,
          std::make_shared<const Layer>(std::move(layers->at(flight_layers::kDayGround))));
    }
    DIGMAP_ASSIGN_OR_RETURN(auto built, Build(site, *model, store, cancel));
    registry.Publish(std::move(built));
    spdlog::info("site {}: fused {} flights", site.id, snap->flights.size());
  }
  return absl::OkStatus();
}

absl::StatusOr<SiteModels::Derived> SiteModels::Derive(const Model& model,
                                                       const LatestFlight* latest,
                                                       const CancelToken& cancel) const {
  Derived out;
  if (model.fused.num_days() > 0) {
    DIGMAP_ASSIGN_OR_RETURN(auto semantic,
                            fuse::BuildSemanticMap(model.fused, params_.regions, cancel));
    out.semantic = std::make_shared<const fuse::SemanticMap>(std::move(semantic));
  }
  // Sparse map: imported, or one node per semantic region and per building of the latest
  // orthophoto (merged per category within 20 m).
  std::optional<reloc::NodeMap> nodes = model.imported_nodes;
  if (!nodes && (out.semantic || (latest && !latest->surface.empty()))) {
    std::vector<reloc::SemanticRegion> regions;
    if (out.semantic) {
      for (const auto& r : out.semantic->regions) {
        if (r.object_class == ObjectClass::kNoise) continue;  // noise is no landmark
        regions.push_back({std::string(ObjectClassName(r.object_class)), r.outline, r.centroid});
      }
    }
    std::vector<reloc::Landmark> landmarks;
    if (latest && !latest->surface.empty()) {
      DIGMAP_ASSIGN_OR_RETURN(auto buildings,
                              surface::ClassAreas(latest->surface, model.fused.grid(),
                                                  static_cast<float>(pipeline::kBuildingSurface),
                                                  params_.min_building_area_m2));
      for (const auto& b : buildings) landmarks.push_back({"building", b.centroid});
    }
    DIGMAP_ASSIGN_OR_RETURN(auto build, reloc::BuildNodeMap(regions, landmarks, params_.nodes));
    nodes = std::move(build.map);
  }
  if (nodes && !nodes->empty()) {
    DIGMAP_ASSIGN_OR_RETURN(out.sparse_map, reloc::RelocMap::Create(std::move(*nodes)));
  }
  return out;
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModels::Assemble(const SiteRecord& site,
                                                                         const Model& model,
                                                                         Derived derived,
                                                                         Store& store) {
  auto snap = std::make_shared<SiteSnapshot>();
  snap->site = site;
  DIGMAP_ASSIGN_OR_RETURN(snap->flights, store.ListFlights(site.id));
  snap->latest = model.latest;
  {
    auto grounds = std::make_shared<DayGroundCache>();
    for (const auto& [id, g] : model.day_grounds) (*grounds)[id] = g.layer;
    snap->day_grounds = std::move(grounds);
  }
  snap->semantic = std::move(derived.semantic);
  snap->sparse_map = std::move(derived.sparse_map);
  snap->sparse_map_imported = model.imported_nodes.has_value();
  return std::shared_ptr<const SiteSnapshot>(std::move(snap));
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModels::Build(const SiteRecord& site,
                                                                      Model& model, Store& store,
                                                                      const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(auto derived, Derive(model, model.latest.get(), cancel));
  return Assemble(site, model, std::move(derived), store);
}

absl::StatusOr<SiteModels::PendingFlight> SiteModels::PrepareFlight(const SiteSnapshot& previous,
                                                                    const FlightData& data) {
  Model* model = Find(previous.site.id);
  if (!model) return absl::NotFoundError(absl::StrCat("no model for site ", previous.site.id));
  DIGMAP_ASSIGN_OR_RETURN(const double days, CaptureTimeDays(data.record.capture_time));
  PendingFlight pending;
  pending.site_id = previous.site.id;
  pending.day_id = model->next_provisional_day;
  pending.capture_time = data.record.capture_time;
  DIGMAP_RETURN_IF_ERROR(model->fused.AddDay(pending.day_id, days, data.detections));
  --model->next_provisional_day;
  auto rest = [&]() -> absl::Status {
    if (!model->latest || data.record.capture_time >= model->latest_time) {
      DIGMAP_ASSIGN_OR_RETURN(pending.latest, MakeLatest(0, data.layers, data.detections));
    }
    if (auto ground = data.layers.Get(flight_layers::kDayGround); ground.ok()) {
      pending.day_ground = std::make_shared<const Layer>(**ground);
    }
    DIGMAP_ASSIGN_OR_RETURN(
        auto derived,
        Derive(*model, pending.latest ? pending.latest.get() : model->latest.get(), {}));
    pending.semantic = std::move(derived.semantic);
    pending.sparse_map = std::move(derived.sparse_map);
    return absl::OkStatus();
  };
  if (auto st = rest(); !st.ok()) {
    AbortFlight(pending);
    return st;
  }
  return pending;
}

void SiteModels::AbortFlight(const PendingFlight& pending) {
  Model* model = Find(pending.site_id);
  if (model) (void)model->fused.RemoveDay(pending.day_id);
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModels::FinishFlight(
    PendingFlight pending, const SiteSnapshot& previous, Store& store, const FlightRecord& flight) {
  Model* model = Find(previous.site.id);
  if (!model) return absl::NotFoundError(absl::StrCat("no model for site ", previous.site.id));
  model->day_of_flight[flight.id] = pending.day_id;
  if (pending.latest) {
    pending.latest->flight_id = flight.id;
    model->latest = std::move(pending.latest);
    model->latest_time = pending.capture_time;
  }
  if (pending.day_ground) CacheDayGround(*model, flight, std::move(pending.day_ground));
  return Assemble(previous.site, *model,
                  {std::move(pending.semantic), std::move(pending.sparse_map)}, store);
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModels::FlightAdded(
    const SiteSnapshot& previous, Store& store, const FlightRecord& flight,
    const FlightData& data) {
  DIGMAP_ASSIGN_OR_RETURN(auto pending, PrepareFlight(previous, data));
  return FinishFlight(std::move(pending), previous, store, flight);
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModels::FlightRemoved(
    const SiteSnapshot& previous, Store& store, std::int64_t flight_id) {
  Model* model = Find(previous.site.id);
  if (!model) return absl::NotFoundError(absl::StrCat("no model for site ", previous.site.id));
  int day_id = static_cast<int>(flight_id);
  if (auto it = model->day_of_flight.find(flight_id); it != model->day_of_flight.end()) {
    day_id = it->second;
    model->day_of_flight.erase(it);
  }
  auto st = model->fused.RemoveDay(day_id);
  if (!st.ok() && !absl::IsNotFound(st)) return st;
  model->day_grounds.erase(flight_id);
  if (model->latest && model->latest->flight_id == flight_id) {
    model->latest.reset();
    model->latest_time.clear();
    DIGMAP_ASSIGN_OR_RETURN(auto flights, store.ListFlights(previous.site.id));
    if (!flights.empty()) {
      DIGMAP_ASSIGN_OR_RETURN(model->latest, LoadLatest(store, flights.back()));
      model->latest_time = flights.back().capture_time;
    }
  }
  return Build(previous.site, *model, store, {});
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModels::LatestSurfaceReplaced(
    const SiteSnapshot& previous, std::int64_t flight_id, Layer surface) {
  Model* model = Find(previous.site.id);
  if (!model) return absl::NotFoundError(absl::StrCat("no model for site ", previous.site.id));
  if (!model->latest || model->latest->flight_id != flight_id) {
    return absl::FailedPreconditionError(
        absl::StrCat("flight ", flight_id, " is no longer the latest of site ", previous.site.id));
  }
  auto latest = std::make_shared<LatestFlight>(*model->latest);
  latest->surface = std::move(surface);
  auto snap = std::make_shared<SiteSnapshot>(previous);
  if (!model->imported_nodes) {
    DIGMAP_ASSIGN_OR_RETURN(auto derived, Derive(*model, latest.get(), {}));
    snap->sparse_map = std::move(derived.sparse_map);
  }
  model->latest = latest;
  snap->latest = std::move(latest);
  snap->costmaps = std::make_shared<CostmapCache>();  // roads changed
  return std::shared_ptr<const SiteSnapshot>(std::move(snap));
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteModels::SparseMapImported(
    const SiteSnapshot& previous, reloc::NodeMap map) {
  Model* model = Find(previous.site.id);
  if (!model) return absl::NotFoundError(absl::StrCat("no model for site ", previous.site.id));
  DIGMAP_ASSIGN_OR_RETURN(auto reloc_map, reloc::RelocMap::Create(map));
  model->imported_nodes = std::move(map);
  auto snap = std::make_shared<SiteSnapshot>(previous);
  snap->sparse_map = std::move(reloc_map);
  snap->sparse_map_imported = true;
  snap->costmaps = previous.costmaps;
  return std::shared_ptr<const SiteSnapshot>(std::move(snap));
}

}  // namespace digmap::server
