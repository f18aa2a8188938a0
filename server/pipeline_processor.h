// The production FlightProcessor: decodes the upload with core/io and runs the core
// perception chain (ground, clusters, competing subclusters, random forest); an orthophoto,
// when uploaded, is classified into surface classes (colour + height above ground).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "core/io/dem_reader.h"
#include "core/pipeline/perception.h"
#include "server/flight_processor.h"
#include "server/model_provider.h"
#include "server/store/store.h"
#include "server/surface_models.h"

namespace digmap::server {

struct PipelineOptions {
  std::int64_t max_source_cells = std::int64_t{1} << 28;  // decoded file size limit
  int max_previous_days = 10;  // newest earlier flights used for the multi-day ground check
  // Sites whose folded ground history is kept between uploads (5 bytes per cell each).
  int max_cached_histories = 8;
  pipeline::PerceptionParams perception;
};

// Thread-safe: flights of different sites run in parallel.
class PipelineProcessor final : public FlightProcessor {
 public:
  PipelineProcessor(Store& store, ModelProvider& models, SurfaceModels& surface_models,
                    PipelineOptions options = {})
      : store_(store),
        models_(models),
        surface_models_(surface_models),
        options_(std::move(options)) {}

  absl::StatusOr<FlightData> Process(const SiteSnapshot& site, const UploadedFlight& flight,
                                     const CancelToken& cancel,
                                     const ProgressFn& progress) override;

 private:
  // Perception buffers are reused across flights: fresh per-cell buffers cost a page fault
  // per 4 KiB on first touch, which is as much as the algorithms on large DEMs.
  std::unique_ptr<pipeline::PerceptionWorkspace> AcquireWorkspace();
  void ReleaseWorkspace(std::unique_ptr<pipeline::PerceptionWorkspace> ws);

  // A site's ground history folded flight by flight (ground::FoldGroundHistory): `ids` are
  // the flights folded, oldest first. An upload folds only the flights of its window that
  // the history lacks (normally the one uploaded before it) instead of all of them.
  struct FoldedHistory {
    std::vector<std::int64_t> ids;
    ground::GroundHistory history;
    std::uint64_t last_use = 0;
  };

  // The ids of the newest earlier flights (at most max_previous_days, captured no later
  // than `flight`), oldest first: the window of the multi-day ground.
  [[nodiscard]] std::vector<std::int64_t> WindowIds(const SiteSnapshot& site,
                                                    const UploadedFlight& flight) const;
  // The day ground of stored flight `id`: from the snapshot's in-memory cache, else from
  // the store (counted in *from_store).
  absl::StatusOr<std::shared_ptr<const Layer>> DayGround(const SiteSnapshot& site,
                                                         std::int64_t id, int* from_store);
  // The site's folded history brought up to `window` (folding what it lacks, or rebuilt
  // from the window's grounds when it does not end with the window's start). *folded counts
  // the flights folded now.
  absl::StatusOr<std::unique_ptr<FoldedHistory>> HistoryFor(const SiteSnapshot& site,
                                                            const std::vector<std::int64_t>& window,
                                                            pipeline::PerceptionWorkspace& ws,
                                                            const CancelToken& cancel,
                                                            int* folded, int* from_store);
  // Keeps `h` for the site's next upload; the least recently used beyond
  // max_cached_histories are dropped.
  void KeepHistory(std::int64_t site_id, std::unique_ptr<FoldedHistory> h);

  Store& store_;
  ModelProvider& models_;
  SurfaceModels& surface_models_;
  const PipelineOptions options_;
  absl::Mutex workspaces_mu_;
  std::vector<std::unique_ptr<pipeline::PerceptionWorkspace>> workspaces_
      ABSL_GUARDED_BY(workspaces_mu_);
  absl::Mutex histories_mu_;
  std::map<std::int64_t, std::unique_ptr<FoldedHistory>> histories_ ABSL_GUARDED_BY(histories_mu_);
  std::uint64_t history_uses_ ABSL_GUARDED_BY(histories_mu_) = 0;
};

// An orthophoto's bytes on the site grid (io::ReadOrthophotoFromBuffer); `what` names it in
// errors ("the orthophoto", "stored orthophoto of flight 3"). Errors of the reader, with
// RESOURCE_EXHAUSTED kept and every other one as `code`.
[[nodiscard]] absl::StatusOr<io::OrthophotoRaster> DecodeOrthophoto(
    std::span<const std::uint8_t> bytes, const SiteGrid& grid, std::int64_t max_source_cells,
    absl::StatusCode code, const std::string& what);

}  // namespace digmap::server
