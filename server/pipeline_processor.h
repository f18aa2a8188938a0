// The production FlightProcessor: decodes the upload with core/io and runs the core
// perception chain (ground, clusters, competing subclusters, random forest); an orthophoto,
// when uploaded, is classified into surface classes (colour + height above ground).
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "core/io/dem_reader.h"
#include "core/pipeline/perception.h"
#include "core/surface/colour_depth.h"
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

  // The upload's orthophoto on the site grid (INVALID_ARGUMENT for a bad one).
  absl::StatusOr<io::OrthophotoRaster> DecodeOrthophoto(const SiteGrid& grid,
                                                        const UploadedFlight& flight) const;
  // Its surface layer by the site's surface model, with the flight's heights above ground
  // (from perception).
  absl::StatusOr<Layer> ClassifyOrthophoto(std::int64_t site_id, const io::OrthophotoRaster& ortho,
                                           const Layer& height_above_ground);

  Store& store_;
  ModelProvider& models_;
  SurfaceModels& surface_models_;
  PipelineOptions options_;
  std::mutex workspaces_mu_;
  std::vector<std::unique_ptr<pipeline::PerceptionWorkspace>> workspaces_;
};

}  // namespace digmap::server
