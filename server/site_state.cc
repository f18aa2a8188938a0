// SiteState: per-site serialized changes, published snapshots, degraded sites.
#include "server/site_state.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/status_macros.h"
#include "core/io/crs.h"
#include "core/pipeline/perception.h"
#include "core/reloc/map_file.h"
#include "core/sitemap/fusion.h"
#include "core/sitemap/latest_flight.h"
#include "digmap/v1/flight.pb.h"
#include "server/pipeline_processor.h"
#include "server/sync.h"

namespace digmap::server {
namespace {

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Errors that say the store or the call failed, not the site's data: they are returned,
// never turned into a degraded site.
bool IsOperational(const absl::Status& st) {
  return absl::IsUnavailable(st) || absl::IsCancelled(st) || absl::IsDeadlineExceeded(st) ||
         absl::IsResourceExhausted(st);
}

// Stored orthophotos passed the upload's limits; only the reader's own bound applies.
const std::int64_t kStoredOrthophotoCells = io::DemReadOptions().max_source_cells;

absl::Status NoOrthophotoError(std::int64_t flight_id) {
  return absl::FailedPreconditionError(absl::StrCat(
      "flight ", flight_id,
      " has no stored orthophoto (uploaded without one, or before digmapd kept them)"));
}

absl::Status SiteDeleted(std::int64_t site_id) {
  return absl::NotFoundError(absl::StrCat("site ", site_id, " was deleted"));
}

// The job of a site that none was asked for since the start.
ReclassificationJob NoJob(std::int64_t site_id) {
  ReclassificationJob job;
  job.site_id = site_id;
  return job;
}

std::vector<sitemap::FusionDay> DaysOf(const std::vector<FlightRecord>& flights) {
  std::vector<sitemap::FusionDay> days;
  for (const auto& f : flights) days.push_back({fuse::DayId{f.id}, f.capture_time});
  return days;
}

}  // namespace

absl::StatusOr<std::unique_ptr<SiteState>> SiteState::Open(
    Store& store, FlightProcessor& processor, ModelProvider& models,
    SurfaceModels& surface_models, IngestQueue& queue, SiteStateOptions options,
    const CancelToken& cancel) {
  DIGMAP_RETURN_IF_ERROR(options.model.fusion.Validate());
  DIGMAP_RETURN_IF_ERROR(options.model.maps.Validate());
  DIGMAP_RETURN_IF_ERROR(options.classifier.Validate());
  std::unique_ptr<SiteState> state(
      new SiteState(store, processor, models, surface_models, queue, std::move(options)));
  DIGMAP_ASSIGN_OR_RETURN(const std::vector<SiteRecord> sites, store.ListSites());
  for (const SiteRecord& site : sites) {
    auto entry = std::make_shared<SiteEntry>(site.id);
    {
      MutexLock lock(&state->mu_);
      state->sites_[site.id] = Slot{entry, site, nullptr, absl::UnavailableError("loading")};
    }
    MutexLock lock(&entry->mu);
    DIGMAP_RETURN_IF_ERROR(state->Reload(*entry, site, cancel));
  }
  state->reclassifier_ = std::thread([s = state.get()] { s->ReclassifyLoop(); });
  // A re-classification that a restart interrupted (or that failed) is finished now: each
  // flight's detections are either all old or all new (one transaction per flight), and the
  // marker stays until the last one is written and the site re-fused.
  for (const SiteRecord& site : sites) {
    DIGMAP_ASSIGN_OR_RETURN(const std::int64_t pending, store.PendingReclassification(site.id));
    if (pending == 0) continue;
    spdlog::info("site {}: resuming the re-classification with model {}", site.id, pending);
    state->RequestReclassification(site.id);
  }
  return state;
}

SiteState::~SiteState() {
  {
    MutexLock lock(&jobs_mu_);
    stopping_ = true;
  }
  stop_.Cancel();
  if (reclassifier_.joinable()) reclassifier_.join();
}

void SiteState::UpdateJob(std::int64_t site_id,
                          const std::function<void(ReclassificationJob&)>& update) {
  MutexLock lock(&jobs_mu_);
  if (auto it = jobs_.find(site_id); it != jobs_.end()) update(it->second);
}

void SiteState::RequestReclassification(std::int64_t site_id) {
  MutexLock lock(&jobs_mu_);
  ReclassificationJob& job = jobs_[site_id];
  job.site_id = site_id;
  ++job.generation;
  // A running job sees the newer generation between flights and starts over.
  if (job.state != ReclassificationState::kQueued &&
      job.state != ReclassificationState::kRunning) {
    job.state = ReclassificationState::kQueued;
    job.error = absl::OkStatus();
    job_queue_.push_back(site_id);
  }
}

void SiteState::ReclassifyLoop() {
  for (;;) {
    std::int64_t site_id = 0, generation = 0;
    {
      MutexLock lock(&jobs_mu_);
      Await(jobs_mu_, [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(jobs_mu_) {
        return stopping_ || !job_queue_.empty();
      });
      if (stopping_) return;
      site_id = job_queue_.front();
      job_queue_.pop_front();
      auto it = jobs_.find(site_id);
      if (it == jobs_.end()) continue;  // the site was deleted while queued
      it->second.state = ReclassificationState::kRunning;
      it->second.flights_done = 0;
      generation = it->second.generation;
    }
    const auto t0 = std::chrono::steady_clock::now();
    absl::Status st = Reclassify(site_id, generation);
    while (absl::IsAborted(st)) {  // superseded by a newer activation: start over
      {
        MutexLock lock(&jobs_mu_);
        auto it = jobs_.find(site_id);
        if (it == jobs_.end() || stopping_) break;
        generation = it->second.generation;
        it->second.flights_done = 0;
      }
      st = Reclassify(site_id, generation);
    }
    const double seconds = Seconds(t0, std::chrono::steady_clock::now());
    if (st.ok()) {
      spdlog::info("site {}: stored flights re-classified in {:.2f} s", site_id, seconds);
    } else {
      spdlog::error("site {}: re-classification failed: {}", site_id, st.ToString());
    }
    UpdateJob(site_id, [&](ReclassificationJob& job) {
      job.state = st.ok() ? ReclassificationState::kDone : ReclassificationState::kFailed;
      job.error = st;
      job.seconds = seconds;
    });
  }
}

absl::Status SiteState::Reclassify(std::int64_t site_id, std::int64_t generation) {
  auto superseded = [&]() -> absl::Status {
    DIGMAP_RETURN_IF_ERROR(stop_.Check());
    MutexLock lock(&jobs_mu_);
    auto it = jobs_.find(site_id);
    if (it == jobs_.end()) return SiteDeleted(site_id);
    if (it->second.generation != generation) return absl::AbortedError("superseded");
    return absl::OkStatus();
  };
  DIGMAP_ASSIGN_OR_RETURN(auto entry, Entry(site_id));
  // The target: the model uploads of the site use from now on (activated before the request).
  DIGMAP_ASSIGN_OR_RETURN(const ActiveModel active, models_.Get(site_id));
  DIGMAP_ASSIGN_OR_RETURN(const std::vector<FlightRecord> flights, store_.ListFlights(site_id));
  UpdateJob(site_id, [&](ReclassificationJob& job) {
    job.model_id = active.record.id;
    job.flights_total = static_cast<int>(flights.size());
  });
  pipeline::PerceptionWorkspace workspace;  // reused from flight to flight
  pipeline::SegmentedFlight segmented;
  for (const FlightRecord& flight : flights) {
    DIGMAP_RETURN_IF_ERROR(superseded());
    // Read and computed without the site's lock (uploads and queries go on); a flight
    // deleted meanwhile is skipped, its rows are gone and an UPDATE never brings them back.
    auto detections = store_.LoadDetections(flight.id);
    absl::StatusOr<LayeredRaster> layers =
        detections.ok() ? store_.LoadLayers(flight.id) : detections.status();
    if (absl::IsNotFound(layers.status())) {
      UpdateJob(site_id, [](ReclassificationJob& job) { ++job.flights_done; });
      continue;
    }
    DIGMAP_RETURN_IF_ERROR(layers.status());
    auto ground = layers->Get(layers::kGround);
    if (!ground.ok()) {
      return absl::DataLossError(absl::StrCat("flight ", flight.id, " has no stored ground"));
    }
    // An unlabelled flight is detected again: the new model's votes choose the subcluster
    // cut (eq. (1)) on the stored layers and ground. A labelled one keeps its detections
    // (a label names a detection id, which must keep meaning the same cells) and only
    // their classes change.
    auto labels = store_.GetLabels(flight.id);
    if (absl::IsNotFound(labels.status())) {
      UpdateJob(site_id, [](ReclassificationJob& job) { ++job.flights_done; });
      continue;
    }
    DIGMAP_RETURN_IF_ERROR(labels.status());
    const pipeline::PerceptionParams& params = options_.classifier.perception;
    const bool redetect = labels->empty();
    if (redetect) {
      DIGMAP_ASSIGN_OR_RETURN(*detections,
                              pipeline::RedetectFlight(*layers, **ground, *active.model, params,
                                                       workspace, segmented, stop_));
    } else {
      DIGMAP_RETURN_IF_ERROR(pipeline::ReclassifyDetections(*layers, **ground, *active.model,
                                                            params, *detections, stop_));
    }
    {
      MutexLock lock(&entry->mu);
      if (entry->deleted) return SiteDeleted(site_id);
      absl::Status written = redetect ? store_.ReplaceDetections(flight.id, *detections)
                                      : store_.UpdateDetectionClasses(flight.id, *detections);
      if (redetect && absl::IsFailedPrecondition(written)) {
        // Labelled since the labels were read: the stored cut stays, classes only (rare;
        // computed under the lock so that no label can come between).
        DIGMAP_ASSIGN_OR_RETURN(*detections, store_.LoadDetections(flight.id));
        DIGMAP_RETURN_IF_ERROR(pipeline::ReclassifyDetections(*layers, **ground, *active.model,
                                                              params, *detections, stop_));
        written = store_.UpdateDetectionClasses(flight.id, *detections);
      }
      if (!written.ok() && !absl::IsNotFound(written)) return written;
    }
    UpdateJob(site_id, [](ReclassificationJob& job) { ++job.flights_done; });
  }
  DIGMAP_RETURN_IF_ERROR(superseded());
  // One new snapshot of the whole site: the model re-fused from the store (every day, the
  // latest flight's views, the regions and the sparse map) under the site's lock; queries
  // read the previous snapshot until Reload publishes.
  MutexLock lock(&entry->mu);
  if (entry->deleted) return SiteDeleted(site_id);
  DIGMAP_ASSIGN_OR_RETURN(const SiteRecord site, store_.GetSite(site_id));
  DIGMAP_RETURN_IF_ERROR(Reload(*entry, site, stop_));
  return store_.FinishReclassification(site_id, active.record.id);
}

absl::StatusOr<ActiveModel> SiteState::ActivateModel(std::int64_t site_id,
                                                     std::int64_t model_id) {
  DIGMAP_ASSIGN_OR_RETURN(auto entry, Entry(site_id));
  MutexLock lock(&entry->mu);
  DIGMAP_RETURN_IF_ERROR(Current(*entry).status());
  DIGMAP_ASSIGN_OR_RETURN(ActiveModel active, models_.Activate(site_id, model_id));
  RequestReclassification(site_id);
  spdlog::info("site {}: model {} activated", site_id, model_id);
  return active;
}

absl::StatusOr<ActiveModel> SiteState::ImportModel(std::int64_t site_id, const std::string& bytes,
                                                   const std::string& description) {
  DIGMAP_ASSIGN_OR_RETURN(auto entry, Entry(site_id));
  MutexLock lock(&entry->mu);
  DIGMAP_RETURN_IF_ERROR(Current(*entry).status());
  DIGMAP_ASSIGN_OR_RETURN(ActiveModel active, models_.Import(site_id, bytes, description));
  RequestReclassification(site_id);
  spdlog::info("site {}: imported model {} ({} bytes)", site_id, active.record.id, bytes.size());
  return active;
}

absl::StatusOr<std::vector<ModelRecord>> SiteState::ListModels(std::int64_t site_id) const {
  DIGMAP_RETURN_IF_ERROR(Get(site_id).status());
  return store_.ListModels(site_id);
}

absl::StatusOr<ModelRecord> SiteState::ExportModel(std::int64_t model_id) const {
  return store_.GetModel(model_id);
}

absl::StatusOr<ReclassificationJob> SiteState::Reclassification(std::int64_t site_id) const {
  DIGMAP_RETURN_IF_ERROR(Get(site_id).status());
  MutexLock lock(&jobs_mu_);
  auto it = jobs_.find(site_id);
  if (it == jobs_.end()) return NoJob(site_id);
  return it->second;
}

absl::StatusOr<ReclassificationJob> SiteState::WaitForReclassification(
    std::int64_t site_id, std::chrono::nanoseconds timeout) const {
  DIGMAP_RETURN_IF_ERROR(Get(site_id).status());
  MutexLock lock(&jobs_mu_);
  auto busy = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(jobs_mu_) {
    auto it = jobs_.find(site_id);
    return it != jobs_.end() && (it->second.state == ReclassificationState::kQueued ||
                                 it->second.state == ReclassificationState::kRunning);
  };
  if (!AwaitWithTimeout(jobs_mu_, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(jobs_mu_) { return !busy(); },
                        timeout)) {
    return absl::DeadlineExceededError(
        absl::StrCat("site ", site_id, " is still being re-classified"));
  }
  auto it = jobs_.find(site_id);
  if (it == jobs_.end()) return NoJob(site_id);
  return it->second;
}

absl::Status SiteState::Reload(SiteEntry& entry, const SiteRecord& site,
                               const CancelToken& cancel) {
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t num_flights = 0;
  auto loaded = [&]() -> absl::StatusOr<std::pair<SiteModel, std::shared_ptr<const SiteSnapshot>>> {
    DIGMAP_ASSIGN_OR_RETURN(const std::vector<FlightRecord> flights, store_.ListFlights(site.id));
    num_flights = flights.size();
    DIGMAP_ASSIGN_OR_RETURN(SiteModel model,
                            SiteModel::Load(site, flights, store_, options_.model, cancel));
    DIGMAP_ASSIGN_OR_RETURN(auto snapshot, model.Snapshot(store_));
    return std::make_pair(std::move(model), std::move(snapshot));
  }();
  if (loaded.ok()) {
    entry.model = std::move(loaded->first);
    Publish(entry, std::move(loaded->second));
    spdlog::info("site {}: fused {} flights in {:.2f} s", site.id, num_flights,
                 Seconds(t0, std::chrono::steady_clock::now()));
    return absl::OkStatus();
  }
  if (IsOperational(loaded.status())) return loaded.status();
  entry.model.reset();
  const absl::Status degraded = absl::DataLossError(
      absl::StrCat("site ", site.id, " ('", site.name, "') is degraded, its stored data cannot be "
                   "read: ", loaded.status().message(),
                   " (delete that flight or the site to serve it again)"));
  spdlog::error("{}", std::string(degraded.message()));
  MutexLock lock(&mu_);
  if (auto it = sites_.find(entry.id); it != sites_.end() && it->second.entry.get() == &entry) {
    it->second.snapshot = nullptr;
    it->second.degraded = degraded;
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteState::Get(std::int64_t site_id) const {
  ReaderMutexLock lock(&mu_);
  auto it = sites_.find(site_id);
  if (it == sites_.end()) return absl::NotFoundError(absl::StrCat("no site with id ", site_id));
  if (!it->second.degraded.ok()) return it->second.degraded;
  return it->second.snapshot;
}

std::vector<SiteListing> SiteState::List() const {
  ReaderMutexLock lock(&mu_);
  std::vector<SiteListing> out;
  out.reserve(sites_.size());
  const auto now = std::chrono::steady_clock::now();
  for (const auto& [id, slot] : sites_) {
    out.push_back({slot.snapshot ? slot.snapshot->site : slot.record,
                   slot.snapshot ? static_cast<int>(slot.snapshot->flights.size()) : 0,
                   slot.degraded,
                   std::chrono::duration<double>(now - slot.published).count()});
  }
  return out;
}

std::size_t SiteState::size() const {
  ReaderMutexLock lock(&mu_);
  return sites_.size();
}

absl::StatusOr<std::shared_ptr<SiteState::SiteEntry>> SiteState::Entry(std::int64_t site_id) const {
  ReaderMutexLock lock(&mu_);
  auto it = sites_.find(site_id);
  if (it == sites_.end()) return absl::NotFoundError(absl::StrCat("no site with id ", site_id));
  return it->second.entry;
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteState::Current(
    const SiteEntry& entry) const {
  if (entry.deleted) return absl::NotFoundError(absl::StrCat("site ", entry.id, " was deleted"));
  return Get(entry.id);
}

void SiteState::Publish(const SiteEntry& entry, std::shared_ptr<const SiteSnapshot> snapshot) {
  MutexLock lock(&mu_);
  auto it = sites_.find(entry.id);
  if (it == sites_.end() || it->second.entry.get() != &entry) return;
  it->second.record = snapshot->site;
  it->second.snapshot = std::move(snapshot);
  it->second.published = std::chrono::steady_clock::now();
  it->second.degraded = absl::OkStatus();
}

absl::StatusOr<FlightRecord> SiteState::GetFlight(std::int64_t flight_id) const {
  DIGMAP_ASSIGN_OR_RETURN(FlightRecord flight, store_.GetFlight(flight_id));
  DIGMAP_RETURN_IF_ERROR(Get(flight.site_id).status());
  return flight;
}

absl::StatusOr<std::pair<FlightRecord, std::shared_ptr<SiteState::SiteEntry>>>
SiteState::FlightEntry(std::int64_t flight_id) const {
  DIGMAP_ASSIGN_OR_RETURN(FlightRecord flight, store_.GetFlight(flight_id));
  DIGMAP_ASSIGN_OR_RETURN(auto entry, Entry(flight.site_id));
  return std::make_pair(std::move(flight), std::move(entry));
}

absl::StatusOr<FlightDetections> SiteState::Detections(std::int64_t flight_id) const {
  FlightDetections out;
  DIGMAP_ASSIGN_OR_RETURN(out.flight, GetFlight(flight_id));
  DIGMAP_ASSIGN_OR_RETURN(out.site, Get(out.flight.site_id));
  DIGMAP_ASSIGN_OR_RETURN(out.detections, store_.LoadDetections(flight_id));
  DIGMAP_ASSIGN_OR_RETURN(out.labels, store_.GetLabels(flight_id));
  return out;
}

absl::StatusOr<LayeredRaster> SiteState::FlightLayers(
    std::int64_t flight_id, const std::vector<std::string>& names) const {
  return store_.LoadLayers(flight_id, names);
}

absl::StatusOr<std::pair<std::shared_ptr<const SiteSnapshot>,
                         std::shared_ptr<const fuse::SemanticMap>>>
SiteState::SemanticMap(std::int64_t site_id, const FusionOverrides& overrides,
                       const CancelToken& cancel) const {
  DIGMAP_ASSIGN_OR_RETURN(auto snap, Get(site_id));
  if (!snap->semantic) {
    return absl::FailedPreconditionError(
        absl::StrCat("site ", site_id, " has no processed flight yet"));
  }
  if (overrides.none()) return std::make_pair(snap, snap->semantic);
  fuse::FusionParams fusion = options_.model.fusion;
  fusion.window_days = overrides.window_days;
  fusion.half_life_days = overrides.half_life_days;
  fuse::RegionParams regions = options_.model.maps.regions;
  if (overrides.region_threshold > 0) regions.threshold = static_cast<float>(overrides.region_threshold);
  const std::vector<sitemap::FusionDay> days = DaysOf(snap->flights);
  DIGMAP_ASSIGN_OR_RETURN(
      auto fused,
      sitemap::FuseDays(
          snap->site.grid, fusion, days,
          [&](const sitemap::FusionDay& day) { return store_.LoadDetections(day.id.value); },
          cancel));
  DIGMAP_ASSIGN_OR_RETURN(auto map, fuse::BuildSemanticMap(fused, regions, cancel));
  return std::make_pair(snap, std::make_shared<const fuse::SemanticMap>(std::move(map)));
}

absl::StatusOr<ActiveModel> SiteState::Classifier(std::int64_t site_id) const {
  DIGMAP_RETURN_IF_ERROR(Get(site_id).status());
  return models_.Get(site_id);
}

absl::StatusOr<ActiveSurfaceModel> SiteState::SurfaceModel(std::int64_t site_id) const {
  DIGMAP_RETURN_IF_ERROR(Get(site_id).status());
  return surface_models_.Get(site_id);
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteState::CreateSite(SiteRecord site) {
  DIGMAP_RETURN_IF_ERROR(site.grid.Validate());
  DIGMAP_RETURN_IF_ERROR(io::ValidateSiteCrs(site.grid.crs));
  if (site.grid.num_cells() > options_.max_site_cells) {
    return absl::InvalidArgumentError(absl::StrCat("site has ", site.grid.num_cells(),
                                                   " cells, more than the limit of ",
                                                   options_.max_site_cells));
  }
  DIGMAP_ASSIGN_OR_RETURN(const SiteRecord stored, store_.CreateSite(std::move(site)));
  auto entry = std::make_shared<SiteEntry>(stored.id);
  MutexLock lock(&entry->mu);
  DIGMAP_ASSIGN_OR_RETURN(SiteModel model, SiteModel::Empty(stored, options_.model));
  entry->model = std::move(model);
  auto snap = std::make_shared<SiteSnapshot>();
  snap->site = stored;
  {
    MutexLock map_lock(&mu_);
    sites_[stored.id] = Slot{entry, stored, snap, absl::OkStatus()};
  }
  spdlog::info("created site {} '{}' ({} x {} cells)", stored.id, stored.name, stored.grid.rows,
               stored.grid.cols);
  return snap;
}

absl::Status SiteState::DeleteSite(std::int64_t site_id) {
  DIGMAP_ASSIGN_OR_RETURN(auto entry, Entry(site_id));
  MutexLock lock(&entry->mu);
  if (entry->deleted) return absl::NotFoundError(absl::StrCat("no site with id ", site_id));
  DIGMAP_RETURN_IF_ERROR(store_.DeleteSite(site_id));
  entry->deleted = true;
  entry->model.reset();
  {
    MutexLock map_lock(&mu_);
    if (auto it = sites_.find(site_id); it != sites_.end() && it->second.entry == entry) {
      sites_.erase(it);
    }
  }
  // Every cache keyed by the site goes with it (ids are never reused, but memory is); a
  // running re-classification stops at its next flight.
  models_.Forget(site_id);
  {
    MutexLock jobs_lock(&jobs_mu_);
    jobs_.erase(site_id);
  }
  spdlog::info("deleted site {}", site_id);
  return absl::OkStatus();
}

absl::StatusOr<AddedFlight> SiteState::AddFlight(std::int64_t site_id, UploadedFlight flight,
                                                 const CancelToken& cancel,
                                                 const UploadProgressFn& progress) {
  DIGMAP_ASSIGN_OR_RETURN(auto snap, Get(site_id));
  DIGMAP_ASSIGN_OR_RETURN(auto entry, Entry(site_id));
  // Idempotency: the same bytes for the same site return the stored flight.
  DIGMAP_ASSIGN_OR_RETURN(auto existing, store_.FindFlightByHash(site_id, flight.content_hash));
  if (existing) return AddedFlight{std::move(*existing), true, std::move(snap)};
  absl::StatusOr<AddedFlight> result = absl::InternalError("the ingest did not run");
  auto done = queue_.Submit([&]() -> absl::Status {
    result = Ingest(*entry, flight, cancel, progress);
    return result.status();
  });
  DIGMAP_RETURN_IF_ERROR(done.get());
  return result;
}

absl::StatusOr<AddedFlight> SiteState::Ingest(SiteEntry& entry, const UploadedFlight& flight,
                                              const CancelToken& cancel,
                                              const UploadProgressFn& progress) {
  MutexLock lock(&entry.mu);
  // Under the site lock: the site may have been deleted, or a concurrent upload of the
  // same bytes may have finished first.
  DIGMAP_ASSIGN_OR_RETURN(auto current, Current(entry));
  DIGMAP_ASSIGN_OR_RETURN(auto again, store_.FindFlightByHash(entry.id, flight.content_hash));
  if (again) return AddedFlight{std::move(*again), true, std::move(current)};
  DIGMAP_RETURN_IF_ERROR(cancel.Check());
  const auto t_process = std::chrono::steady_clock::now();
  DIGMAP_ASSIGN_OR_RETURN(
      FlightData data,
      processor_.Process(*current, flight, cancel, [&](int stage, double f, const std::string& m) {
        progress(stage, 0.2 + 0.7 * f, m, 0);
      }));
  DIGMAP_RETURN_IF_ERROR(cancel.Check());
  DIGMAP_ASSIGN_OR_RETURN(data.record.id, store_.ReserveFlightId());
  const auto t_store = std::chrono::steady_clock::now();
  progress(v1::STAGE_STORING, 0.9, "storing", 0);
  // The commit (tile compression, SQLite, fsync) runs on a second thread while this one
  // fuses the day into the site's model. Nothing is published before the commit returned
  // OK: a failed commit takes the day out of the model again, and a crash loses only
  // memory (the restart rebuilds the model from the store).
  auto commit = std::async(std::launch::async, [&] { return store_.CommitFlight(data); });
  auto pending = entry.model->PrepareFlight(data);
  const auto t_fused = std::chrono::steady_clock::now();
  absl::StatusOr<FlightRecord> rec = commit.get();
  const auto t_committed = std::chrono::steady_clock::now();
  if (!rec.ok()) {
    if (pending.ok()) entry.model->AbortFlight(*pending);
    return rec.status();
  }
  progress(v1::STAGE_FUSING, 0.95, "fusing", rec->id);
  auto snap = pending.ok() ? entry.model->FinishFlight(std::move(*pending), store_)
                           : absl::StatusOr<std::shared_ptr<const SiteSnapshot>>(pending.status());
  spdlog::info(
      "flight {} of site {}: process {:.2f} s, store {:.2f} s in parallel with fuse + regions + "
      "sparse map {:.2f} s, snapshot {:.2f} s",
      rec->id, entry.id, Seconds(t_process, t_store), Seconds(t_store, t_committed),
      Seconds(t_store, t_fused), Seconds(t_committed, std::chrono::steady_clock::now()));
  if (!snap.ok()) {
    // The flight is durable; the model is rebuilt from the store (or the site degraded).
    spdlog::error("site {}: snapshot after flight {} failed: {}; reloading the site", entry.id,
                  rec->id, snap.status().ToString());
    DIGMAP_RETURN_IF_ERROR(Reload(entry, current->site, {}));
    return AddedFlight{*std::move(rec), false, Get(entry.id).value_or(nullptr)};
  }
  Publish(entry, *snap);
  return AddedFlight{*std::move(rec), false, *std::move(snap)};
}

absl::Status SiteState::DeleteFlight(std::int64_t flight_id) {
  DIGMAP_ASSIGN_OR_RETURN(auto found, FlightEntry(flight_id));
  const FlightRecord flight = std::move(found.first);
  const std::shared_ptr<SiteEntry> entry = std::move(found.second);
  MutexLock lock(&entry->mu);
  if (entry->deleted) return absl::NotFoundError(absl::StrCat("no flight with id ", flight_id));
  DIGMAP_RETURN_IF_ERROR(store_.DeleteFlight(flight_id));
  spdlog::info("deleted flight {} of site {}", flight_id, flight.site_id);
  if (entry->model) {
    auto snap = entry->model->FlightRemoved(flight_id, store_);
    if (snap.ok()) {
      Publish(*entry, *std::move(snap));
      return absl::OkStatus();
    }
    spdlog::error("site {}: snapshot after deleting flight {} failed: {}; reloading the site",
                  entry->id, flight_id, snap.status().ToString());
  }
  // A degraded site (or a model that failed): load it again; it may serve again.
  DIGMAP_ASSIGN_OR_RETURN(const SiteRecord site, store_.GetSite(entry->id));
  return Reload(*entry, site, {});
}

absl::StatusOr<std::shared_ptr<const SiteSnapshot>> SiteState::ImportSparseMap(
    std::int64_t site_id, const std::string& map_text) {
  DIGMAP_ASSIGN_OR_RETURN(reloc::NodeMap nodes, reloc::ImportMapText(map_text));
  DIGMAP_ASSIGN_OR_RETURN(auto entry, Entry(site_id));
  MutexLock lock(&entry->mu);
  DIGMAP_ASSIGN_OR_RETURN(auto current, Current(*entry));
  // Nodes may lie beside the site (a pole outside the fence), not kilometres away: that is a
  // map of another site or in another CRS (it was stored and served before).
  constexpr double kMaxNodeOutsideM = 500.0;
  const SiteGrid& g = current->site.grid;
  for (std::size_t i = 0; i < nodes.nodes().size(); ++i) {
    const WorldPoint p = nodes.nodes()[i].position;
    const double dx = std::max({g.origin_x - p.x, p.x - (g.origin_x + g.width_m()), 0.0});
    const double dy = std::max({g.origin_y - p.y, p.y - (g.origin_y + g.height_m()), 0.0});
    if (std::hypot(dx, dy) > kMaxNodeOutsideM) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "sparse map node %d at (%.1f, %.1f) lies %.0f m outside site %d (x %.1f..%.1f, "
          "y %.1f..%.1f in %s; at most %.0f m allowed): a map of another site or CRS?",
          i + 1, p.x, p.y, std::hypot(dx, dy), site_id, g.origin_x, g.origin_x + g.width_m(),
          g.origin_y, g.origin_y + g.height_m(), g.crs.substr(0, 64), kMaxNodeOutsideM));
    }
  }
  DIGMAP_RETURN_IF_ERROR(store_.SaveSparseMap(site_id, map_text));
  DIGMAP_ASSIGN_OR_RETURN(auto next, entry->model->SparseMapImported(std::move(nodes), *current));
  Publish(*entry, next);
  spdlog::info("site {}: imported a sparse map of {} nodes", site_id,
               next->sparse_map ? next->sparse_map->nodes().size() : 0);
  return next;
}

absl::Status SiteState::LabelDetections(
    std::int64_t flight_id, const std::vector<std::pair<std::int64_t, ObjectClass>>& labels) {
  DIGMAP_RETURN_IF_ERROR(GetFlight(flight_id).status());
  return store_.SetLabels(flight_id, labels);
}

absl::StatusOr<LabelledArea> SiteState::LabelArea(std::int64_t flight_id,
                                                  const pipeline::AreaLabel& label) {
  DIGMAP_ASSIGN_OR_RETURN(const FlightRecord flight, GetFlight(flight_id));
  DIGMAP_ASSIGN_OR_RETURN(const auto site, Get(flight.site_id));
  DIGMAP_RETURN_IF_ERROR(pipeline::ValidateAreaPolygon(site->site.grid, label.area));
  DIGMAP_ASSIGN_OR_RETURN(const LayeredRaster layers, store_.LoadLayers(flight_id));
  DIGMAP_ASSIGN_OR_RETURN(const Layer* ground, layers.Get(layers::kGround));
  DIGMAP_ASSIGN_OR_RETURN(const std::vector<CellIndex> cells,
                          pipeline::AreaObjectCells(layers, *ground, label.area));
  if (cells.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "no cell of flight ", flight_id, " inside the area stands more than ",
        pipeline::kAreaObjectMinHeight, " m above its ground: the area holds no object"));
  }
  DIGMAP_ASSIGN_OR_RETURN(const std::vector<Detection> detections,
                          store_.LoadDetections(flight_id));
  AreaLabelRecord record;
  record.flight_id = flight_id;
  record.object_class = label.object_class;
  record.area = label.area;
  LabelledArea out;
  DIGMAP_ASSIGN_OR_RETURN(out.record, store_.AddAreaLabel(std::move(record)));
  out.num_cells = static_cast<std::int64_t>(cells.size());
  out.replaced_detections =
      pipeline::DetectionsReplacedBy(detections, {label.object_class, cells, true});
  return out;
}

absl::Status SiteState::LabelSurface(std::int64_t flight_id, const Layer* labels) {
  DIGMAP_RETURN_IF_ERROR(GetFlight(flight_id).status());
  DIGMAP_ASSIGN_OR_RETURN(const bool has_ortho, store_.HasOrthophoto(flight_id));
  if (!has_ortho) {
    // A flight deleted between the two reads has no orthophoto either: NOT_FOUND, not a
    // misleading FAILED_PRECONDITION (the stress test's concurrent deletes met this).
    DIGMAP_RETURN_IF_ERROR(GetFlight(flight_id).status());
    return NoOrthophotoError(flight_id);
  }
  return store_.SetSurfaceLabels(flight_id, labels);
}

absl::Status SiteState::LabelledFlights(const SiteSnapshot& site,
                                        const std::vector<std::int64_t>& flight_ids,
                                        const CancelToken& cancel,
                                        std::vector<LayeredRaster>& dems,
                                        std::vector<pipeline::FlightTruth>& truths) {
  for (const auto& f : site.flights) {
    if (!flight_ids.empty() &&
        std::find(flight_ids.begin(), flight_ids.end(), f.id) == flight_ids.end()) {
      continue;
    }
    DIGMAP_ASSIGN_OR_RETURN(auto labels, store_.GetLabels(f.id));
    DIGMAP_ASSIGN_OR_RETURN(const auto area_records, store_.GetAreaLabels(f.id));
    if (labels.empty() && area_records.empty()) continue;
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    DIGMAP_ASSIGN_OR_RETURN(auto detections, store_.LoadDetections(f.id));
    DIGMAP_ASSIGN_OR_RETURN(auto stored, store_.LoadLayers(f.id));
    // Area labels become objects of the cells standing in them (on the stored ground).
    std::vector<pipeline::AreaLabel> areas;
    for (const AreaLabelRecord& r : area_records) areas.push_back({r.object_class, r.area});
    DIGMAP_ASSIGN_OR_RETURN(const Layer* ground, stored.Get(layers::kGround));
    DIGMAP_ASSIGN_OR_RETURN(const auto area_objects,
                            pipeline::AreaObjects(stored, *ground, areas));
    for (std::string_view derived : {layers::kDayGround, layers::kGround, layers::kSurface}) {
      stored.Remove(derived);
    }
    dems.push_back(std::move(stored));
    truths.push_back(pipeline::TruthFromLabels(detections, labels, area_objects));
  }
  return absl::OkStatus();
}

absl::StatusOr<TrainedClassifier> SiteState::TrainClassifier(
    std::int64_t site_id, const std::vector<std::int64_t>& flight_ids, const CancelToken& cancel,
    const std::vector<std::int64_t>& other_site_ids) {
  DIGMAP_ASSIGN_OR_RETURN(auto snap, Get(site_id));
  std::vector<std::shared_ptr<const SiteSnapshot>> other_snaps;
  for (std::int64_t other : other_site_ids) {
    if (other == site_id) {
      return absl::InvalidArgumentError(
          absl::StrCat("site ", site_id, " is the site trained, not another site"));
    }
    DIGMAP_ASSIGN_OR_RETURN(auto o, Get(other));
    other_snaps.push_back(std::move(o));
  }
  MutexLock training(&training_mu_);
  // The labelled flights, oldest first, with their DEMs as uploaded and their truths.
  std::vector<LayeredRaster> dems;
  std::vector<pipeline::FlightTruth> truths;
  DIGMAP_RETURN_IF_ERROR(LabelledFlights(*snap, flight_ids, cancel, dems, truths));
  if (dems.size() < 2) {
    return absl::FailedPreconditionError(absl::StrCat(
        "training needs at least 2 labelled flights; site ", site_id, " has ", dems.size()));
  }
  // Every labelled flight of the other sites joins the training sets (never held out).
  std::vector<std::vector<LayeredRaster>> other_dems(other_snaps.size());
  std::vector<pipeline::OtherSiteFlights> others(other_snaps.size());
  for (std::size_t k = 0; k < other_snaps.size(); ++k) {
    DIGMAP_RETURN_IF_ERROR(
        LabelledFlights(*other_snaps[k], {}, cancel, other_dems[k], others[k].truths));
    for (const auto& d : other_dems[k]) others[k].dems.push_back(&d);
  }
  std::vector<const LayeredRaster*> dem_ptrs;
  for (const auto& d : dems) dem_ptrs.push_back(&d);
  DIGMAP_ASSIGN_OR_RETURN(auto trained,
                          pipeline::TrainSiteClassifier(snap->site.grid, dem_ptrs, truths,
                                                        options_.classifier, cancel, others));
  DIGMAP_ASSIGN_OR_RETURN(auto entry, Entry(site_id));
  MutexLock lock(&entry->mu);
  DIGMAP_RETURN_IF_ERROR(Current(*entry).status());
  DIGMAP_ASSIGN_OR_RETURN(ActiveModel active,
                          models_.SetSiteModel(site_id, trained.model, trained.description,
                                               &trained.counts));
  // The stored flights follow the new model in the background (docs/models.md).
  RequestReclassification(site_id);
  spdlog::info("site {}: trained model {} ({})", site_id, active.record.id, trained.description);
  return TrainedClassifier{std::move(active),   trained.counts, trained.folds,
                           trained.confusion,   trained.labels, std::move(trained.warnings),
                           trained.train_flights, trained.other_site_flights};
}

absl::StatusOr<TrainedSurfaceModel> SiteState::TrainSurfaceModel(std::int64_t site_id,
                                                                 const CancelToken& cancel) {
  DIGMAP_ASSIGN_OR_RETURN(auto snap, Get(site_id));
  MutexLock training(&training_mu_);
  const auto t0 = std::chrono::steady_clock::now();
  const SiteGrid& grid = snap->site.grid;
  std::vector<pipeline::LabelledSurface> flights;
  for (const FlightRecord& f : snap->flights) {
    DIGMAP_ASSIGN_OR_RETURN(auto labels, store_.LoadSurfaceLabels(f.id));
    if (!labels) continue;
    DIGMAP_RETURN_IF_ERROR(cancel.Check());
    DIGMAP_ASSIGN_OR_RETURN(auto bytes, store_.LoadOrthophoto(f.id));
    if (!bytes) return NoOrthophotoError(f.id);
    DIGMAP_ASSIGN_OR_RETURN(
        auto ortho, DecodeOrthophoto(*bytes, grid, kStoredOrthophotoCells, absl::StatusCode::kDataLoss,
                                     absl::StrCat("the stored orthophoto of flight ", f.id)));
    DIGMAP_ASSIGN_OR_RETURN(auto stored, store_.LoadLayers(f.id));
    DIGMAP_ASSIGN_OR_RETURN(Layer height, sitemap::HeightAboveGround(stored));
    DIGMAP_ASSIGN_OR_RETURN(auto labelled,
                            pipeline::MakeLabelledSurface(ortho.rows, ortho.cols,
                                                          std::move(ortho.rgb), ortho.covered,
                                                          std::move(height), *labels));
    flights.push_back(std::move(labelled));
  }
  if (flights.size() < 2) {
    return absl::FailedPreconditionError(
        absl::StrCat("training needs surface labels on at least 2 flights; site ", site_id,
                     " has ", flights.size()));
  }
  DIGMAP_ASSIGN_OR_RETURN(auto trained, pipeline::TrainSiteSurfaceModel(flights, cancel));
  TrainedSurfaceModel out{{}, std::move(trained), 0};
  // Stored, then the latest flight's surface by the new model: stored, then published.
  DIGMAP_ASSIGN_OR_RETURN(auto entry, Entry(site_id));
  MutexLock lock(&entry->mu);
  DIGMAP_ASSIGN_OR_RETURN(auto current, Current(*entry));
  DIGMAP_ASSIGN_OR_RETURN(out.model,
                          surface_models_.SetSiteModel(site_id, std::move(out.training.model),
                                                       out.training.description));
  if (current->latest) {
    const std::int64_t latest_id = current->latest->flight_id;
    DIGMAP_ASSIGN_OR_RETURN(auto bytes, store_.LoadOrthophoto(latest_id));
    if (bytes) {
      DIGMAP_ASSIGN_OR_RETURN(
          auto ortho,
          DecodeOrthophoto(*bytes, grid, kStoredOrthophotoCells, absl::StatusCode::kDataLoss,
                           absl::StrCat("the stored orthophoto of flight ", latest_id)));
      DIGMAP_ASSIGN_OR_RETURN(
          Layer surface,
          surface_models_.Classify(site_id, ortho, current->latest->height_above_ground));
      DIGMAP_RETURN_IF_ERROR(store_.ReplaceFlightLayer(latest_id, std::string(layers::kSurface),
                                                       surface));
      DIGMAP_ASSIGN_OR_RETURN(
          auto next, entry->model->LatestSurfaceReplaced(latest_id, std::move(surface), *current));
      Publish(*entry, std::move(next));
      out.reclassified_flight_id = latest_id;
    }
  }
  spdlog::info("site {}: surface model trained in {:.2f} s ({})", site_id,
               Seconds(t0, std::chrono::steady_clock::now()), out.training.description);
  return out;
}

}  // namespace digmap::server
