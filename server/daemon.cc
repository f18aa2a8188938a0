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
#include <sstream>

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

namespace {

// Whether `address` (host:port, as gRPC takes it) binds loopback only: 127.0.0.0/8, ::1,
// localhost, or a unix socket. Anything else (0.0.0.0, [::], a name, an interface address)
// may be reachable from the network.
bool IsLoopback(const std::string& address) {
  if (address.rfind("unix:", 0) == 0) return true;
  std::string host = address.substr(0, address.rfind(':'));
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

absl::StatusOr<std::string> ReadPem(const std::string& path, const char* key) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  if (!in || !(text << in.rdbuf())) {
    return absl::FailedPreconditionError(absl::StrCat(key, ": cannot read '", path, "'"));
  }
  if (text.str().find("-----BEGIN ") == std::string::npos) {
    return absl::FailedPreconditionError(absl::StrCat(key, ": '", path, "' is not a PEM file"));
  }
  return text.str();
}

// The listening credentials: TLS (mTLS with a client CA) when configured, else plaintext,
// which is allowed on loopback or a network the operator declared trusted only.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> ListenCredentials(
    const ServerConfig& config) {
  if (config.tls_cert.empty()) {
    if (!IsLoopback(config.listen_address) && !config.trusted_network) {
      return absl::FailedPreconditionError(absl::StrCat(
          "refusing to listen on '", config.listen_address,
          "' in plaintext: that address is not loopback. Set tls_cert and tls_key (TLS), or "
          "trusted_network = true if only trusted machines can reach it, or listen on "
          "127.0.0.1 (docs/security.md)"));
    }
    return grpc::InsecureServerCredentials();
  }
  grpc::SslServerCredentialsOptions options(
      config.tls_client_ca.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                   : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  DIGMAP_ASSIGN_OR_RETURN(std::string cert, ReadPem(config.tls_cert, "tls_cert"));
  DIGMAP_ASSIGN_OR_RETURN(std::string key, ReadPem(config.tls_key, "tls_key"));
  options.pem_key_cert_pairs.push_back({std::move(key), std::move(cert)});
  if (!config.tls_client_ca.empty()) {
    DIGMAP_ASSIGN_OR_RETURN(options.pem_root_certs, ReadPem(config.tls_client_ca, "tls_client_ca"));
  }
  return grpc::SslServerCredentials(options);
}

}  // namespace

absl::StatusOr<int> LockDataDir(const std::string& data_dir) {
  const std::string lock_path = (std::filesystem::path(data_dir) / "digmapd.lock").string();
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot open '", lock_path, "': ", std::strerror(errno)));
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    char pid[32] = {0};
    const ssize_t n = ::pread(fd, pid, sizeof(pid) - 1, 0);
    ::close(fd);
    return absl::FailedPreconditionError(absl::StrCat(
        "data dir '", data_dir, "' is in use by another digmapd",
        n > 0 ? absl::StrCat(" (pid ", std::string(pid, static_cast<std::size_t>(n)), ")") : "",
        "; stop it first or give this one another --data-dir"));
  }
  const std::string me = std::to_string(::getpid());
  if (::ftruncate(fd, 0) != 0 ||
      ::pwrite(fd, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
    spdlog::warn("could not write the pid into '{}'", lock_path);
  }
  return fd;
}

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
  // One daemon per data dir (see LockDataDir).
  DIGMAP_ASSIGN_OR_RETURN(lock_fd_, LockDataDir(config_.data_dir));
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
  DIGMAP_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ServerCredentials> credentials,
                          ListenCredentials(config_));
  grpc::ServerBuilder builder;
  builder.AddListeningPort(config_.listen_address, credentials, &bound_port_);
  // Access first: a denied call's status is replaced there, and the metrics interceptor
  // after it counts what the client got.
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  if (services_->access) interceptors.push_back(services_->access->InterceptorFactory());
  interceptors.push_back(std::make_unique<MetricsInterceptorFactory>());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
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
      out.push_back({"digmap_max_rss_bytes",
                     "max_rss_mb in bytes: above it expensive calls are refused (0: off).", "",
                     static_cast<double>(services->memory.cap_bytes())});
      out.push_back({"digmap_memory_refusals_total",
                     "Calls refused because the resident set was above max_rss_mb.", "",
                     static_cast<double>(services->memory.refused())});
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
  spdlog::info("digmapd serving on port {} (data dir '{}'; {}; auth {})", bound_port_,
               config_.data_dir,
               config_.tls_cert.empty()        ? "plaintext"
               : config_.tls_client_ca.empty() ? "TLS"
                                               : "mTLS",
               services_->access ? "on" : "off");
  if (!services_->access && !IsLoopback(config_.listen_address)) {
    spdlog::warn(
        "auth is off on '{}': any client that reaches it may change every site "
        "(digmapd token create --role admin; docs/security.md)",
        config_.listen_address);
  }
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
