// Daemon lifecycle.
#include "server/daemon.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/io/dem_reader.h"
#include "server/detection_service.h"
#include "server/flight_service.h"
#include "server/ingest_queue.h"
#include "server/model_provider.h"
#include "server/pipeline_processor.h"
#include "server/query_service.h"
#include "server/reloc_service.h"
#include "server/semantic_map_service.h"
#include "server/server_info_service.h"
#include "server/site_service.h"
#include "server/site_state.h"
#include "server/model_files.h"
#include "server/store/sqlite_store.h"
#include "server/surface_models.h"
#include "server/surface_service.h"
#include "server/sync.h"

namespace digmap::server {

// The full names of the services digmapd answers health checks for.
constexpr const char* kServiceNames[] = {
    v1::ServerInfo::service_full_name(),         v1::SiteService::service_full_name(),
    v1::FlightService::service_full_name(),      v1::DetectionService::service_full_name(),
    v1::SemanticMapService::service_full_name(), v1::QueryService::service_full_name(),
    v1::RelocalizationService::service_full_name(), v1::SurfaceService::service_full_name()};

// Everything digmapd runs, in construction order (destroyed in reverse: services first, the
// store last). Built by Configure once the default models are loaded and the store's sites
// are open.
class Daemon::Services {
 public:
  Services(const ServerConfig& config, std::unique_ptr<Store> store_in, Clock& clock_in)
      : clock(clock_in),
        store(std::move(store_in)),
        model_provider(*store),
        surface_models(*store),
        processor(*store, model_provider, surface_models, PipelineOptions{}),
        queue(config.workers),
        calls(clock),
        server_info(config.data_dir, clock) {}

  // Opens the sites and builds the services on them.
  absl::Status Open(const ServerConfig& config, std::unique_ptr<reloc::SessionManager> sessions) {
    SiteStateOptions options;
    options.max_site_cells = config.max_site_cells;
    DIGMAP_ASSIGN_OR_RETURN(
        state, SiteState::Open(*store, processor, model_provider, surface_models, queue, options));
    sites = std::make_unique<SiteService>(*state);
    flights = std::make_unique<FlightService>(*state, progress, calls,
                                              FlightLimits{config.max_upload_bytes});
    detections = std::make_unique<DetectionService>(*state, calls);
    semantic = std::make_unique<SemanticMapService>(*state, calls);
    queries = std::make_unique<QueryService>(*state, calls);
    reloc = std::make_unique<RelocalizationService>(*state, std::move(sessions));
    surface = std::make_unique<SurfaceService>(*state, calls);
    return absl::OkStatus();
  }

  // The gRPC services, for registration and per-service health.
  [[nodiscard]] std::vector<grpc::Service*> All() {
    return {&server_info, sites.get(),   flights.get(), detections.get(),
            semantic.get(), queries.get(), reloc.get(),   surface.get()};
  }

  Clock& clock;
  std::unique_ptr<Store> store;
  ModelProvider model_provider;
  SurfaceModels surface_models;
  PipelineProcessor processor;
  IngestQueue queue;
  ProgressHub progress;
  CallWatcher calls;
  std::unique_ptr<SiteState> state;
  ServerInfoService server_info;
  std::unique_ptr<SiteService> sites;
  std::unique_ptr<FlightService> flights;
  std::unique_ptr<DetectionService> detections;
  std::unique_ptr<SemanticMapService> semantic;
  std::unique_ptr<QueryService> queries;
  std::unique_ptr<RelocalizationService> reloc;
  std::unique_ptr<SurfaceService> surface;
};

Daemon::Daemon(ServerConfig config) : config_(std::move(config)) {}

Daemon::~Daemon() { Shutdown(std::chrono::milliseconds(0)); }

absl::Status Daemon::Configure() {
  if (auto st = config_.Validate(); !st.ok()) return st;
  std::error_code ec;
  std::filesystem::create_directories(config_.data_dir, ec);
  if (ec) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot create data dir '", config_.data_dir, "': ", ec.message()));
  }
  const auto probe = std::filesystem::path(config_.data_dir) / ".digmapd-write-probe";
  {
    std::ofstream out(probe);
    if (!(out << "ok")) {
      return absl::FailedPreconditionError(
          absl::StrCat("data dir '", config_.data_dir, "' is not writable"));
    }
  }
  std::filesystem::remove(probe, ec);
  const std::string db_path = (std::filesystem::path(config_.data_dir) / "digmap.db").string();
  auto store = OpenSqliteStore(db_path);
  if (!store.ok()) {
    return absl::Status(store.status().code(),
                        absl::StrCat("store '", db_path, "': ", store.status().message()));
  }
  Clock& clock = RealClock();
  reloc::SessionParams session_params;
  session_params.tracker.filter.candidates.spawn_every_step = false;  // see reloc.proto
  auto sessions =
      reloc::SessionManager::Create(session_params, [&clock] { return clock.SteadyNow(); });
  if (!sessions.ok()) return sessions.status();
  auto services = std::make_unique<Services>(config_, std::move(*store), clock);
  absl::StatusOr<std::string> model_file =
      ResolveModelFile(config_.default_model_file, kDefaultModelFileName, "default_model_file");
  if (!model_file.ok()) return model_file.status();
  if (auto st = services->model_provider.Init(*model_file); !st.ok()) {
    return absl::Status(st.code(), absl::StrCat("default model: ", st.message()));
  }
  absl::StatusOr<std::string> surface_file = ResolveModelFile(
      config_.default_surface_model_file, kDefaultSurfaceModelFileName,
      "default_surface_model_file");
  if (!surface_file.ok()) return surface_file.status();
  if (auto st = services->surface_models.Init(*surface_file); !st.ok()) {
    return absl::Status(st.code(), absl::StrCat("default surface model: ", st.message()));
  }
  if (auto st = services->Open(config_, std::move(*sessions)); !st.ok()) {
    return absl::Status(st.code(), absl::StrCat("opening the sites: ", st.message()));
  }
  const std::vector<SiteListing> listed = services->state->List();
  const auto degraded = std::count_if(listed.begin(), listed.end(),
                                      [](const SiteListing& s) { return !s.status.ok(); });
  spdlog::info("store '{}' open and checked: {} sites ({} degraded)", db_path, listed.size(),
               degraded);
  // GDAL's drivers and PROJ's database, loaded now rather than in the first upload.
  const auto t_warm = std::chrono::steady_clock::now();
  std::set<std::string> crss = {SiteGrid{}.crs};
  for (const SiteListing& s : listed) crss.insert(s.site.grid.crs);
  for (const std::string& crs : crss) {
    if (auto st = io::WarmUpDemReader(crs); !st.ok()) spdlog::warn("warm-up: {}", st.ToString());
  }
  spdlog::info("raster reader warmed up in {:.2f} s",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t_warm).count());
  services_ = std::move(services);
  return absl::OkStatus();
}

absl::Status Daemon::Start() {
  if (!services_) return absl::FailedPreconditionError("Start() before Configure()");
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(config_.listen_address, grpc::InsecureServerCredentials(), &bound_port_);
  builder.SetMaxReceiveMessageSize(static_cast<int>(config_.max_message_bytes));
  builder.SetMaxSendMessageSize(static_cast<int>(config_.max_message_bytes));
  builder.SetSyncServerOption(grpc::ServerBuilder::MIN_POLLERS, config_.rpc_min_pollers);
  builder.SetSyncServerOption(grpc::ServerBuilder::MAX_POLLERS, config_.rpc_max_pollers);
  for (grpc::Service* service : services_->All()) builder.RegisterService(service);
  server_ = builder.BuildAndStart();
  if (!server_ || bound_port_ == 0) {
    server_.reset();
    return absl::UnavailableError(absl::StrCat("cannot listen on '", config_.listen_address, "'"));
  }
  // The data dir was checked by Configure(); once the services are registered we serve.
  // Configure() opened, migrated and checked the store and loaded every site: the server
  // and each of its services (grpc.health.v1 by service name, e.g. digmap.v1.QueryService)
  // serve.
  auto* health = server_->GetHealthCheckService();
  health->SetServingStatus(true);
  for (const char* name : kServiceNames) health->SetServingStatus(name, true);
  if (!config_.port_file.empty()) {
    std::ofstream(config_.port_file) << bound_port_ << "\n";
  }
  spdlog::info("digmapd serving on port {} (data dir '{}')", bound_port_, config_.data_dir);
  return absl::OkStatus();
}

void Daemon::Wait() {
  if (server_) server_->Wait();
}

void Daemon::Shutdown(std::chrono::milliseconds grace) {
  {
    MutexLock lock(&mu_);
    if (shut_down_ || !server_) return;
    shut_down_ = true;
  }
  spdlog::info("digmapd shutting down (grace {} ms)", grace.count());
  server_->GetHealthCheckService()->Shutdown();
  server_->Shutdown(std::chrono::system_clock::now() + grace);
  services_->queue.Stop();
}

}  // namespace digmap::server
