// Daemon lifecycle.
#include "server/daemon.h"

#include <filesystem>
#include <fstream>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "server/server_info_service.h"
#include "server/site_registry.h"
#include "server/site_service.h"
#include "server/store/sqlite_store.h"

namespace digmap::server {

class Daemon::Services {
 public:
  Services(const ServerConfig& config, std::unique_ptr<Store> store_in)
      : store(std::move(store_in)),
        server_info(config.data_dir),
        sites(*store, registry, SiteLimits{config.max_site_cells}) {}
  std::unique_ptr<Store> store;
  SiteRegistry registry;
  ServerInfoService server_info;
  SiteService sites;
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
  auto services = std::make_unique<Services>(config_, std::move(*store));
  if (auto st = services->registry.LoadAll(*services->store); !st.ok()) return st;
  spdlog::info("store '{}' open and checked: {} sites", db_path, services->registry.All().size());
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
  builder.RegisterService(&services_->server_info);
  builder.RegisterService(&services_->sites);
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
}

}  // namespace digmap::server
