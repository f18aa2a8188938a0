// The state of every site digmapd serves, and the one owner of its changes. Modelled on
// leveldb's DB: safe for concurrent use without external synchronization; reads never wait
// for a write (they get the published snapshot); the writes of one site are serialized
// inside, each holding that site's lock from its first read to the publication of its
// result. No lock is lent out.
//
// Locks, in the order they may be taken (never the other way):
//   training_mu_      one training at a time (CPU and memory), held across its read phase
//   SiteEntry::mu     one per site: every change of that site (add/delete flight, delete
//                     site, import map, install a trained model, re-classify), and the
//                     site's model (SiteModel) it guards
//   mu_               the map of sites and their published snapshots; held only to look up
//                     or swap, never across I/O or computation
//   jobs_mu_          the re-classification jobs and their queue (a leaf: taken under a
//                     site's lock or alone, never around another lock)
//   (below: ModelProvider, the store's locks, the ingest queue's)
//
// A site whose stored data cannot be loaded at Open (a corrupt tile, detection blob or site
// row) is degraded: its calls answer DATA_LOSS naming the site and the flight, the other
// sites serve normally. Deleting the site, or the flight named, is allowed and reloads it.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/common/cancel.h"
#include "core/fuse/semantic_regions.h"
#include "core/pipeline/evaluation.h"
#include "core/pipeline/site_training.h"
#include "server/flight_processor.h"
#include "server/ingest_queue.h"
#include "server/model_provider.h"
#include "server/site_model.h"
#include "server/site_snapshot.h"
#include "server/store/store.h"
#include "server/surface_models.h"

namespace digmap::server {

struct SiteStateOptions {
  SiteModelParams model;
  pipeline::SiteClassifierParams classifier;  // TrainClassifier
  std::int64_t max_site_cells = std::int64_t{1} << 26;  // CreateSite refuses larger grids
};

// What AddFlight stored (or found stored) and the snapshot that shows it.
struct AddedFlight {
  FlightRecord flight;
  bool duplicate = false;  // the same bytes were stored before: nothing changed
  std::shared_ptr<const SiteSnapshot> snapshot;
};

// Progress of an upload: stage (v1::Stage), fraction of the whole upload in [0, 1], a
// message, the flight id once it has one (else 0).
using UploadProgressFn = std::function<void(int stage, double fraction,
                                            const std::string& message, std::int64_t flight_id)>;

// A site listed with its flight count; `status` is DATA_LOSS for a degraded site.
struct SiteListing {
  SiteRecord site;
  int num_flights = 0;
  absl::Status status;
  double snapshot_age_seconds = 0.0;  // since its snapshot was published
};

struct TrainedClassifier {
  ActiveModel model;
  pipeline::ClassCounts counts;  // the held-out score (pipeline::TrainSiteClassifier)
  // Its report (pipeline::SiteClassifierTraining): held-out flights (0: scored on the
  // newest), confusion matrix, labelled objects per class, warnings.
  int folds = 0;
  pipeline::ConfusionMatrix confusion{};
  std::array<std::int64_t, kNumObjectClasses> labels{};
  std::vector<std::string> warnings;
  int train_flights = 0;       // the site's own labelled flights the model learnt from
  int other_site_flights = 0;  // and those of the other sites
};

struct TrainedSurfaceModel {
  ActiveSurfaceModel model;
  pipeline::SiteSurfaceTraining training;  // its model moved into `model`
  std::int64_t reclassified_flight_id = 0;  // the latest flight, re-classified (0: none)
};

// A flight's detections with the operator's labels, and the site they belong to.
struct FlightDetections {
  std::shared_ptr<const SiteSnapshot> site;
  FlightRecord flight;
  std::vector<Detection> detections;
  std::vector<std::pair<std::int64_t, ObjectClass>> labels;
};

// An area label as stored, with the object it makes on its flight.
struct LabelledArea {
  AreaLabelRecord record;
  std::int64_t num_cells = 0;                  // cells of the object (AreaObjectCells)
  std::vector<std::int64_t> replaced_detections;  // more than half of their cells in it
};

// The background re-classification of a site's stored flights after its active model
// changed (docs/models.md).
enum class ReclassificationState {
  kNone = 0,     // never asked for since the start (or the marker was cleared)
  kQueued = 1,   // waiting for the re-classifier thread
  kRunning = 2,
  kDone = 3,     // every stored flight carries the model's classes; the snapshot published
  kFailed = 4,   // `error` says why; the store's marker stays, a restart resumes
};
struct ReclassificationJob {
  std::int64_t site_id = 0;
  std::int64_t model_id = 0;  // the model the flights are (being) re-classified with
  ReclassificationState state = ReclassificationState::kNone;
  int flights_done = 0;
  int flights_total = 0;
  double seconds = 0.0;  // of the last run, when done
  absl::Status error;
  std::int64_t generation = 0;  // bumped by every request; a running job that sees a newer
                                // one starts over with the then active model
};

// Fusion settings of a semantic map fused anew (0 = the site's own).
struct FusionOverrides {
  int window_days = 0;
  double half_life_days = 0.0;
  double region_threshold = 0.0;
  [[nodiscard]] bool none() const {
    return window_days == 0 && half_life_days == 0 && region_threshold == 0;
  }
};

class SiteState {
 public:
  // Loads every site of `store` (one SiteModel each; corrupt ones degraded) and publishes
  // their snapshots. The references must outlive the state; `queue` runs AddFlight's
  // ingests. Errors of listing the store's sites; CANCELLED / DEADLINE_EXCEEDED.
  [[nodiscard]] static absl::StatusOr<std::unique_ptr<SiteState>> Open(
      Store& store, FlightProcessor& processor, ModelProvider& models,
      SurfaceModels& surface_models, IngestQueue& queue, SiteStateOptions options = {},
      const CancelToken& cancel = {});
  SiteState(const SiteState&) = delete;
  SiteState& operator=(const SiteState&) = delete;

  // --- Reads: the published snapshot; never wait for a write. ---

  // NOT_FOUND for an unknown (or deleted) site, DATA_LOSS for a degraded one.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> Get(
      std::int64_t site_id) const ABSL_LOCKS_EXCLUDED(mu_);
  // Every site by id, degraded ones included (with their status).
  [[nodiscard]] std::vector<SiteListing> List() const ABSL_LOCKS_EXCLUDED(mu_);
  [[nodiscard]] std::size_t size() const ABSL_LOCKS_EXCLUDED(mu_);
  // A flight of a site that is served: NOT_FOUND, DATA_LOSS (degraded site).
  [[nodiscard]] absl::StatusOr<FlightRecord> GetFlight(std::int64_t flight_id) const;
  [[nodiscard]] absl::StatusOr<FlightDetections> Detections(std::int64_t flight_id) const;
  // The stored layers `names` of a flight (all when empty), read from the store.
  // NOT_FOUND for an unknown flight or layer.
  [[nodiscard]] absl::StatusOr<LayeredRaster> FlightLayers(
      std::int64_t flight_id, const std::vector<std::string>& names) const;
  // The site's semantic map: the snapshot's, or with `overrides` one fused anew from the
  // stored detections. FAILED_PRECONDITION before the first flight.
  [[nodiscard]] absl::StatusOr<std::pair<std::shared_ptr<const SiteSnapshot>,
                                         std::shared_ptr<const fuse::SemanticMap>>>
  SemanticMap(std::int64_t site_id, const FusionOverrides& overrides,
              const CancelToken& cancel) const;
  // The classifier uploads of the site use.
  [[nodiscard]] absl::StatusOr<ActiveModel> Classifier(std::int64_t site_id) const;
  // The site's surface model (DATA_LOSS for a corrupt stored one).
  [[nodiscard]] absl::StatusOr<ActiveSurfaceModel> SurfaceModel(std::int64_t site_id) const;

  // --- Writes: serialized per site. ---

  // Validates and stores a new site (ids are never reused), publishes its empty snapshot.
  // INVALID_ARGUMENT for a bad grid, a CRS that is no projected metre CRS
  // (io::ValidateSiteCrs) or a grid over max_site_cells; ALREADY_EXISTS for a taken name.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> CreateSite(SiteRecord site);
  // Deletes the site with its flights and models, and everything cached for it. Waits for
  // the site's running change. NOT_FOUND when unknown (or deleted meanwhile).
  [[nodiscard]] absl::Status DeleteSite(std::int64_t site_id);
  // The add-flight transaction, on the ingest queue: under the site's lock, a repeated
  // upload (same bytes) returns the stored flight; else the processor turns `flight` into
  // FlightData (core perception), the commit runs in parallel with the fusion of the day
  // into the site's model, a failed commit takes the day out again, and the new snapshot is
  // published only after the commit returned OK. NOT_FOUND / DATA_LOSS for the site (also
  // when it is deleted while the upload waits), errors of the processor and the store,
  // CANCELLED / DEADLINE_EXCEEDED from `cancel`, UNAVAILABLE at shutdown.
  [[nodiscard]] absl::StatusOr<AddedFlight> AddFlight(std::int64_t site_id, UploadedFlight flight,
                                                      const CancelToken& cancel,
                                                      const UploadProgressFn& progress);
  // Deletes a flight and takes it out of the site's model. NOT_FOUND when unknown. On a
  // degraded site, the site is loaded again afterwards (it may serve again).
  [[nodiscard]] absl::Status DeleteFlight(std::int64_t flight_id);
  // An operator's sparse map file (reloc::ImportMapText) replaces the derived node map.
  // INVALID_ARGUMENT for a bad file (naming the line).
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> ImportSparseMap(
      std::int64_t site_id, const std::string& map_text);
  // Stores operator labels of a flight's detections. NOT_FOUND for unknown ids.
  [[nodiscard]] absl::Status LabelDetections(
      std::int64_t flight_id, const std::vector<std::pair<std::int64_t, ObjectClass>>& labels);
  // Stores an operator's area label of a flight (docs/models.md): the polygon validated
  // (pipeline::ValidateAreaPolygon on the site's grid: INVALID_ARGUMENT), the object it makes
  // on the flight's stored layers and ground (pipeline::AreaObjectCells; INVALID_ARGUMENT
  // when no cell inside stands above kAreaObjectMinHeight). NOT_FOUND for an unknown flight.
  [[nodiscard]] absl::StatusOr<LabelledArea> LabelArea(std::int64_t flight_id,
                                                       const pipeline::AreaLabel& label);
  // Stores (null: removes) operator surface labels of a flight's orthophoto.
  // FAILED_PRECONDITION when the flight has no stored orthophoto.
  [[nodiscard]] absl::Status LabelSurface(std::int64_t flight_id, const Layer* labels);
  // Trains the site's classifier from its labelled flights (all, or `flight_ids`) with
  // pipeline::TrainSiteClassifier outside the site's lock, then makes it the site's active
  // model under it. FAILED_PRECONDITION for fewer than 2 labelled flights; NOT_FOUND when
  // the site or a flight is deleted meanwhile.
  // The labelled flights of `other_site_ids` (every one) join the training sets but are
  // never held out (multi-site training); NOT_FOUND for an unknown other site,
  // INVALID_ARGUMENT for the site itself among them.
  [[nodiscard]] absl::StatusOr<TrainedClassifier> TrainClassifier(
      std::int64_t site_id, const std::vector<std::int64_t>& flight_ids,
      const CancelToken& cancel, const std::vector<std::int64_t>& other_site_ids = {});
  // Makes a stored model the site's active one (activate, roll back; ModelProvider::Activate)
  // under the site's lock, then re-classifies the stored flights in the background.
  [[nodiscard]] absl::StatusOr<ActiveModel> ActivateModel(std::int64_t site_id,
                                                          std::int64_t model_id);
  // A model file from another site (ModelProvider::Import: INVALID_ARGUMENT for bytes that
  // are no usable model) becomes the site's active model; re-classifies in the background.
  [[nodiscard]] absl::StatusOr<ActiveModel> ImportModel(std::int64_t site_id,
                                                        const std::string& bytes,
                                                        const std::string& description);
  // The site's model versions (its own and the global ones), by id; and one with its bytes.
  [[nodiscard]] absl::StatusOr<std::vector<ModelRecord>> ListModels(std::int64_t site_id) const;
  [[nodiscard]] absl::StatusOr<ModelRecord> ExportModel(std::int64_t model_id) const;
  // The site's re-classification job (state kNone when none ran since the start).
  [[nodiscard]] absl::StatusOr<ReclassificationJob> Reclassification(std::int64_t site_id) const
      ABSL_LOCKS_EXCLUDED(jobs_mu_);
  // Waits until the site's job is neither queued nor running, at most `timeout`; the job.
  // DEADLINE_EXCEEDED when it still runs.
  [[nodiscard]] absl::StatusOr<ReclassificationJob> WaitForReclassification(
      std::int64_t site_id, std::chrono::nanoseconds timeout) const ABSL_LOCKS_EXCLUDED(jobs_mu_);
  ~SiteState();

  // Trains the site's surface model from its flights' surface labels
  // (pipeline::TrainSiteSurfaceModel), then under the site's lock stores it, re-classifies
  // the latest flight's orthophoto with it and publishes. FAILED_PRECONDITION for fewer
  // than 2 labelled flights.
  [[nodiscard]] absl::StatusOr<TrainedSurfaceModel> TrainSurfaceModel(std::int64_t site_id,
                                                                      const CancelToken& cancel);

 private:
  // One site: its write lock and the model the lock guards.
  struct SiteEntry {
    explicit SiteEntry(std::int64_t id) : id(id) {}
    const std::int64_t id;
    absl::Mutex mu;
    bool deleted ABSL_GUARDED_BY(mu) = false;
    std::optional<SiteModel> model ABSL_GUARDED_BY(mu);  // empty while degraded
  };
  struct Slot {
    std::shared_ptr<SiteEntry> entry;
    SiteRecord record;
    std::shared_ptr<const SiteSnapshot> snapshot;  // null while degraded
    absl::Status degraded;                         // DATA_LOSS naming site and flight
    std::chrono::steady_clock::time_point published = std::chrono::steady_clock::now();
  };

  SiteState(Store& store, FlightProcessor& processor, ModelProvider& models,
            SurfaceModels& surface_models, IngestQueue& queue, SiteStateOptions options)
      : store_(store),
        processor_(processor),
        models_(models),
        surface_models_(surface_models),
        queue_(queue),
        options_(std::move(options)) {}

  // Asks the re-classifier thread to re-classify the site's stored flights with its active
  // model (queued once; a running job of the site starts over).
  void RequestReclassification(std::int64_t site_id) ABSL_LOCKS_EXCLUDED(jobs_mu_);
  // The re-classifier thread: runs the queued sites' jobs until the state is destroyed.
  void ReclassifyLoop() ABSL_LOCKS_EXCLUDED(jobs_mu_);
  // One job: every stored flight of the site re-classified (one store transaction per
  // flight), then the site's model re-fused from the store and one snapshot published,
  // then the store's marker cleared. ABORTED when a newer request superseded it.
  [[nodiscard]] absl::Status Reclassify(std::int64_t site_id, std::int64_t generation)
      ABSL_LOCKS_EXCLUDED(jobs_mu_);
  // Updates the site's job under jobs_mu_ (nothing when the job is gone: site deleted).
  void UpdateJob(std::int64_t site_id, const std::function<void(ReclassificationJob&)>& update)
      ABSL_LOCKS_EXCLUDED(jobs_mu_);

  // The site's entry (degraded ones too). NOT_FOUND when unknown.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<SiteEntry>> Entry(std::int64_t site_id) const
      ABSL_LOCKS_EXCLUDED(mu_);
  // The snapshot writers of `entry` start from. NOT_FOUND when deleted, DATA_LOSS when
  // degraded.
  [[nodiscard]] absl::StatusOr<std::shared_ptr<const SiteSnapshot>> Current(
      const SiteEntry& entry) const ABSL_SHARED_LOCKS_REQUIRED(entry.mu) ABSL_LOCKS_EXCLUDED(mu_);
  // Makes `snapshot` the site's published one.
  void Publish(const SiteEntry& entry, std::shared_ptr<const SiteSnapshot> snapshot)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(entry.mu) ABSL_LOCKS_EXCLUDED(mu_);
  // Loads `site`'s model from the store and publishes its snapshot; when its data cannot
  // be read the site is degraded instead (OK is returned). Errors that are no fault of the
  // site's data (UNAVAILABLE, CANCELLED, ...) are returned and change nothing.
  [[nodiscard]] absl::Status Reload(SiteEntry& entry, const SiteRecord& site,
                                    const CancelToken& cancel)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(entry.mu) ABSL_LOCKS_EXCLUDED(mu_);
  // The add-flight transaction, under the site's lock (on an ingest worker).
  [[nodiscard]] absl::StatusOr<AddedFlight> Ingest(SiteEntry& entry, const UploadedFlight& flight,
                                                   const CancelToken& cancel,
                                                   const UploadProgressFn& progress)
      ABSL_LOCKS_EXCLUDED(entry.mu);
  // The labelled flights of `site` (all, or those of `flight_ids`), oldest first: their DEMs
  // as uploaded and their truths (detection and area labels), appended.
  [[nodiscard]] absl::Status LabelledFlights(const SiteSnapshot& site,
                                             const std::vector<std::int64_t>& flight_ids,
                                             const CancelToken& cancel,
                                             std::vector<LayeredRaster>& dems,
                                             std::vector<pipeline::FlightTruth>& truths);
  // A flight of a site that is served (GetFlight) with that site's entry.
  [[nodiscard]] absl::StatusOr<std::pair<FlightRecord, std::shared_ptr<SiteEntry>>> FlightEntry(
      std::int64_t flight_id) const;

  Store& store_;
  FlightProcessor& processor_;
  ModelProvider& models_;
  SurfaceModels& surface_models_;
  IngestQueue& queue_;
  const SiteStateOptions options_;
  absl::Mutex training_mu_;
  mutable absl::Mutex mu_;
  std::map<std::int64_t, Slot> sites_ ABSL_GUARDED_BY(mu_);
  // The re-classification jobs by site and the queue of the thread that runs them. A leaf
  // lock: taken under a site's lock (a request), never held while taking another.
  mutable absl::Mutex jobs_mu_;
  std::map<std::int64_t, ReclassificationJob> jobs_ ABSL_GUARDED_BY(jobs_mu_);
  std::deque<std::int64_t> job_queue_ ABSL_GUARDED_BY(jobs_mu_);
  bool stopping_ ABSL_GUARDED_BY(jobs_mu_) = false;
  CancelToken stop_;  // cancels a running job when the state is destroyed
  std::thread reclassifier_;
};

}  // namespace digmap::server
