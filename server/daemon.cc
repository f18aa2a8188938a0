// Daemon lifecycle.
#include "server/daemon.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>

#include "absl/strings/str_cat.h"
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
#include "server/site_models.h"
#include "server/site_registry.h"
#include "server/site_service.h"
#include "server/store/sqlite_store.h"
#include "server/model_files.h"
#include "server/surface_models.h"
#include "server/surface_service.h"

namespace digmap::server {

class Daemon::Services {
 public:
  Services(const ServerConfig& config, std::unique_ptr<Store> store_in,
           std::unique_ptr<reloc::SessionManager> sessions)
      : store(std::move(store_in)),
        model_provider(*store),
        surface_models(*store),
        processor(*store, model_provider, surface_models, PipelineOptions{}),
        queue(config.workers),
        server_info(config.data_dir),
        sites(*store, registry, models, SiteLimits{config.max_site_cells}),
        flights(*store, registry, models, processor, queue, progress,
                FlightLimits{config.max_upload_bytes}),
        detections(*store, registry, model_provider, PipelineOptions{}),
        semantic(*store, registry, models.params()),
        queries(registry),
        reloc(
            *store, registry, models,
            [this](std::int64_t site) -> std::mutex& { return flights.SiteMutex(site); },
            std::move(sessions)),
        surface(*store, registry, models, surface_models,
                [this](std::int64_t site) -> std::mutex& { return flights.SiteMutex(site); }) {}
  std::unique_ptr<Store> store;
  SiteRegistry registry;
  SiteModels models;
  ModelProvider model_provider;
  SurfaceModels surface_models;
  PipelineProcessor processor;
  IngestQueue queue;
  ProgressHub progress;
  ServerInfoService server_info;
  SiteService sites;
  FlightService flights;
  DetectionService detections;
  SemanticMapService semantic;
  QueryService queries;
  RelocalizationService reloc;
  SurfaceService surface;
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
  reloc::SessionParams session_params;
  session_params.tracker.spawn_every_step = false;  // see reloc.proto
  auto sessions = reloc::SessionManager::Create(session_params);
  if (!sessions.ok()) return sessions.status();
  auto services = std::make_unique<Services>(config_, std::move(*store), std::move(*sessions));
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
  if (auto st = services->registry.LoadAll(*services->store); !st.ok()) return st;
  if (auto st = services->models.LoadAll(*services->store, services->registry); !st.ok()) {
    return absl::Status(st.code(), absl::StrCat("rebuilding the site models: ", st.message()));
  }
  spdlog::info("store '{}' open and checked: {} sites", db_path, services->registry.All().size());
  // GDAL's drivers and PROJ's database, loaded now rather than in the first upload.
  const auto t_warm = std::chrono::steady_clock::now();
  std::set<std::string> crss = {SiteGrid{}.crs};
  for (const auto& snap : services->registry.All()) crss.insert(snap->site.grid.crs);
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
  builder.RegisterService(&services_->server_info);
  builder.RegisterService(&services_->sites);
  builder.RegisterService(&services_->flights);
  builder.RegisterService(&services_->detections);
  builder.RegisterService(&services_->semantic);
  builder.RegisterService(&services_->queries);
  builder.RegisterService(&services_->reloc);
  builder.RegisterService(&services_->surface);
  server_ = builder.BuildAndStart();
  if (!server_ || bound_port_ == 0) {
    server_.reset();
    return absl::UnavailableError(absl::StrCat("cannot listen on '", config_.listen_address, "'"));
  }
  // The data dir was checked by Configure(); once the services are registered we serve.
  auto* health = server_->GetHealthCheckService();
  health->SetServingStatus(false);  // NOT_SERVING until the store is open and checked
  // Configure() opened, migrated and checked the store and loaded every site.
  health->SetServingStatus(true);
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
    std::lock_guard lock(mu_);
    if (shut_down_ || !server_) return;
    shut_down_ = true;
  }
  spdlog::info("digmapd shutting down (grace {} ms)", grace.count());
  server_->GetHealthCheckService()->Shutdown();
  server_->Shutdown(std::chrono::system_clock::now() + grace);
  services_->queue.Stop();
}

}  // namespace digmap::server
