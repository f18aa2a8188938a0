// digmap.v1.ServerInfo: version, uptime and store location.
#pragma once

#include <chrono>
#include <string>

#include "digmap/v1/server.grpc.pb.h"
#include "server/access.h"
#include "server/clock.h"

namespace digmap::server {

class ServerInfoService final : public digmap::v1::ServerInfo::Service {
 public:
  ServerInfoService(std::string data_dir, const Clock& clock);
  // Set once, before serving (Services::Open makes the access control after this service).
  void set_access(const AccessControl& access) { access_ = &access; }

  grpc::Status GetServerInfo(grpc::ServerContext* context,
                             const digmap::v1::GetServerInfoRequest* request,
                             digmap::v1::GetServerInfoResponse* response) override;

 private:
  std::string data_dir_;
  const Clock& clock_;
  const AccessControl* access_ = &AccessControl::Off();
  std::chrono::steady_clock::time_point started_;
};

}  // namespace digmap::server
