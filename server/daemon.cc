// Daemon lifecycle.
#include "server/daemon.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/io/dem_reader.h"
#include "server/metrics.h"
#include "server/model_files.h"
#include "server/services.h"
#include "server/store/sqlite_store.h"
#include "server/sync.h"

namespace digmap::server {

// The full names of the services digmapd answers health checks for.
constexpr const char* kServiceNames[] = {
    v1::ServerInfo::service_full_name(),         v1::SiteService::service_full_name(),
    v1::FlightService::service_full_name(),      v1::DetectionService::service_full_name(),
    v1::SemanticMapService::service_full_name(), v1::QueryService::service_full_name(),
    v1::RelocalizationService::service_full_name(), v1::SurfaceService::service_full_name(),
    v1::ExportService::service_full_name(),      v1::OperationsService::service_full_name()};

Daemon::Daemon(ServerConfig config) : config_(std::move(config)) {}

Daemon::~Daemon() {
  Shutdown(std::chrono::milliseconds(0));
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the data dir's lock
}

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
  // One daemon per data dir: two would serve diverging views of one store (and Debian's
  // SQLite has a WAL bug with two writers). flock is released when the process ends, even on
  // SIGKILL, so a crash leaves no stale lock.
  const std::string lock_path = (std::filesystem::path(config_.data_dir) / "digmapd.lock").string();
  lock_fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot open '", lock_path, "': ", std::strerror(errno)));
  }
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    char pid[32] = {0};
    const ssize_t n = ::pread(lock_fd_, pid, sizeof(pid) - 1, 0);
    ::close(lock_fd_);
    lock_fd_ = -1;
    return absl::FailedPreconditionError(absl::StrCat(
        "data dir '", config_.data_dir, "' is in use by another digmapd",
        n > 0 ? absl::StrCat(" (pid ", std::string(pid, static_cast<std::size_t>(n)), ")") : "",
        "; stop it first or give this one another --data-dir"));
  }
  const std::string me = std::to_string(::getpid());
  if (::ftruncate(lock_fd_, 0) != 0 ||
      ::pwrite(lock_fd_, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
    spdlog::warn("could not write the pid into '{}'", lock_path);
  }
  const std::string db_path = (std::filesystem::path(config_.data_dir) / "digmap.db").string();
  auto store = OpenSqliteStore(db_path);
  if (!store.ok()) {
    return absl::Status(store.status().code(),
                        absl::StrCat("store '", db_path, "': ", store.status().message()));
  }
  auto services = std::make_unique<Services>(config_, std::move(*store), RealClock());
  absl::StatusOr<std::string> model_file =
      ResolveModelFile(config_.default_model_file, kDefaultModelFileName, "default_model_file");
  if (!model_file.ok()) return model_file.status();
  absl::StatusOr<std::string> surface_file = ResolveModelFile(
      config_.default_surface_model_file, kDefaultSurfaceModelFileName,
      "default_surface_model_file");
  if (!surface_file.ok()) return surface_file.status();
  if (auto st = services->LoadModels(*model_file, *surface_file); !st.ok()) return st;
  if (auto st = services->Open(config_); !st.ok()) {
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
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<MetricsInterceptorFactory>());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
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
  if (!config_.metrics_address.empty()) {
    metrics_ = std::make_unique<MetricsHttpServer>();
    Services* services = services_.get();
    auto gauges = [services] {
      std::vector<GaugeSample> out;
      out.push_back({"digmap_ingest_queued", "Uploads waiting for an ingest worker.", "",
                     static_cast<double>(services->queue.queued())});
      out.push_back({"digmap_ingest_running", "Uploads being processed now.", "",
                     static_cast<double>(services->queue.running())});
      out.push_back({"digmap_resident_memory_bytes", "Resident set size of digmapd.", "",
                     static_cast<double>(ResidentBytes())});
      const std::vector<SiteListing> sites = services->state->List();
      out.push_back({"digmap_sites", "Sites served (degraded ones included).", "",
                     static_cast<double>(sites.size())});
      for (const SiteListing& s : sites) {
        out.push_back({"digmap_site_flights", "Flights of a site.",
                       absl::StrCat("site=\"", s.site.id, "\""), static_cast<double>(s.num_flights)});
      }
      for (const SiteListing& s : sites) {
        out.push_back({"digmap_site_snapshot_age_seconds",
                       "Seconds since the site's current map snapshot was published.",
                       absl::StrCat("site=\"", s.site.id, "\""), s.snapshot_age_seconds});
      }
      for (const SiteListing& s : sites) {
        out.push_back({"digmap_site_degraded", "1 when the site is served degraded (DATA_LOSS).",
                       absl::StrCat("site=\"", s.site.id, "\""), s.status.ok() ? 0.0 : 1.0});
      }
      return out;
    };
    if (auto st = metrics_->Start(config_.metrics_address, std::move(gauges)); !st.ok()) {
      server_->Shutdown();
      server_.reset();
      return st;
    }
    spdlog::info("metrics on http://{}:{}/metrics",
                 config_.metrics_address.substr(0, config_.metrics_address.rfind(':')),
                 metrics_->port());
  }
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
  if (metrics_) metrics_->Stop();
  services_->Stop();
}

}  // namespace digmap::server
