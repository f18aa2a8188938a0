// Services: building digmapd's parts in order.
#include "server/services.h"

#include <spdlog/spdlog.h>

#include <algorithm>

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
      memory(config.max_rss_mb),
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
  // auth = auto: on once any token was ever created (revoked ones count, so revoking the
  // last token does not open the server).
  DIGMAP_ASSIGN_OR_RETURN(std::vector<TokenRecord> tokens, store->ListTokens());
  if (config.auth == "on" || (config.auth == "auto" && !tokens.empty())) {
    access = std::make_unique<AccessControl>(
        tokens, [s = store.get()](std::int64_t flight_id) -> absl::StatusOr<std::int64_t> {
          DIGMAP_ASSIGN_OR_RETURN(FlightRecord flight, s->GetFlight(flight_id));
          return flight.site_id;
        });
  }
  if (access) {
    const auto active = std::count_if(tokens.begin(), tokens.end(),
                                      [](const TokenRecord& t) { return t.revoked_unix == 0; });
    spdlog::info("auth on: {} active API tokens", active);
    if (active == 0) {
      spdlog::warn("auth is on but no token is active: every call but health is refused "
                   "(digmapd token create --role admin)");
    }
  }
  const AccessControl& checks = access ? *access : AccessControl::Off();
  server_info.set_access(checks);
  sites = std::make_unique<SiteService>(*state, checks);
  flights = std::make_unique<FlightService>(*state, progress, calls,
                                            FlightLimits{config.max_upload_bytes,
                                                         std::chrono::seconds(config.upload_idle_timeout_s)},
                                            checks);
  detections = std::make_unique<DetectionService>(*state, calls, checks);
  semantic = std::make_unique<SemanticMapService>(*state, calls, checks);
  site_queries = std::make_unique<SiteQueries>(*state);
  queries = std::make_unique<QueryService>(*site_queries, calls, checks);
  exports = std::make_unique<ExportService>(*state, *site_queries, calls, checks);
  operations.set_access(checks);
  reloc = std::make_unique<RelocalizationService>(*state, std::move(sessions), checks);
  surface = std::make_unique<SurfaceService>(*state, calls, checks);
  flights->set_memory_guard(&memory);
  exports->set_memory_guard(&memory);
  detections->set_memory_guard(&memory);
  surface->set_memory_guard(&memory);
  site_queries->set_memory_guard(&memory);
  return absl::OkStatus();
}

std::vector<grpc::Service*> Services::All() {
  return {&server_info,   sites.get(),   flights.get(), detections.get(),
          semantic.get(), queries.get(), reloc.get(),   surface.get(), exports.get(),
          &operations};
}

}  // namespace digmap::server
