// Services: building digmapd's parts in order.
#include "server/services.h"

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/reloc/session_manager.h"

namespace digmap::server {

Services::Services(const ServerConfig& config, std::unique_ptr<Store> store_in, Clock& clock_in)
    : clock(clock_in),
      store(std::move(store_in)),
      model_provider(*store),
      surface_models(*store),
      processor(*store, model_provider, surface_models, PipelineOptions{}),
      queue(config.workers, static_cast<std::size_t>(config.max_queued_uploads)),
      calls(clock),
      server_info(config.data_dir, clock),
      operations(*store, config.data_dir, config.backup_keep, clock) {}

absl::Status Services::LoadModels(const std::string& model_file,
                                  const std::string& surface_model_file) {
  if (auto st = model_provider.Init(model_file); !st.ok()) {
    return absl::Status(st.code(), absl::StrCat("default model: ", st.message()));
  }
  if (auto st = surface_models.Init(surface_model_file); !st.ok()) {
    return absl::Status(st.code(), absl::StrCat("default surface model: ", st.message()));
  }
  return absl::OkStatus();
}

absl::Status Services::Open(const ServerConfig& config) {
  reloc::SessionParams session_params;
  session_params.tracker.filter.candidates.spawn_every_step = false;  // see reloc.proto
  DIGMAP_ASSIGN_OR_RETURN(
      auto sessions,
      reloc::SessionManager::Create(session_params, [this] { return clock.SteadyNow(); }));
  SiteStateOptions options;
  options.max_site_cells = config.max_site_cells;
  DIGMAP_ASSIGN_OR_RETURN(
      state, SiteState::Open(*store, processor, model_provider, surface_models, queue, options));
  sites = std::make_unique<SiteService>(*state);
  flights = std::make_unique<FlightService>(*state, progress, calls,
                                            FlightLimits{config.max_upload_bytes});
  detections = std::make_unique<DetectionService>(*state, calls);
  semantic = std::make_unique<SemanticMapService>(*state, calls);
  site_queries = std::make_unique<SiteQueries>(*state);
  queries = std::make_unique<QueryService>(*site_queries, calls);
  exports = std::make_unique<ExportService>(*state, *site_queries, calls);
  reloc = std::make_unique<RelocalizationService>(*state, std::move(sessions));
  surface = std::make_unique<SurfaceService>(*state, calls);
  return absl::OkStatus();
}

std::vector<grpc::Service*> Services::All() {
  return {&server_info,   sites.get(),   flights.get(), detections.get(),
          semantic.get(), queries.get(), reloc.get(),   surface.get(), exports.get(),
          &operations};
}

}  // namespace digmap::server
