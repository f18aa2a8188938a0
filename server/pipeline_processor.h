// The production FlightProcessor: decodes the upload with core/io and runs the core
// perception chain (ground, clusters, competing subclusters, random forest); an orthophoto,
// when uploaded, is classified into surface classes (colour + height above ground).
#pragma once

#include <cstdint>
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

  // The newest earlier flights' day grounds (oldest first) for the multi-day consistency
  // check: from the snapshot's in-memory cache, else from the store.
  absl::StatusOr<std::vector<std::shared_ptr<const Layer>>> PreviousGrounds(
      const SiteSnapshot& site, const UploadedFlight& flight, int* from_store);

  Store& store_;
  ModelProvider& models_;
  SurfaceModels& surface_models_;
  const PipelineOptions options_;
  absl::Mutex workspaces_mu_;
  std::vector<std::unique_ptr<pipeline::PerceptionWorkspace>> workspaces_
      ABSL_GUARDED_BY(workspaces_mu_);
};

// An orthophoto's bytes on the site grid (io::ReadOrthophotoFromBuffer); `what` names it in
// errors ("the orthophoto", "stored orthophoto of flight 3"). Errors of the reader, with
// RESOURCE_EXHAUSTED kept and every other one as `code`.
[[nodiscard]] absl::StatusOr<io::OrthophotoRaster> DecodeOrthophoto(
    std::span<const std::uint8_t> bytes, const SiteGrid& grid, std::int64_t max_source_cells,
    absl::StatusCode code, const std::string& what);

}  // namespace digmap::server
