// ServerInfo service.
#include "server/server_info_service.h"

#include "core/common/object_class.h"
#include "server/version.h"

namespace digmap::server {

ServerInfoService::ServerInfoService(std::string data_dir, const Clock& clock)
    : data_dir_(std::move(data_dir)), clock_(clock), started_(clock.SteadyNow()) {}

grpc::Status ServerInfoService::GetServerInfo(grpc::ServerContext* context,
                                              const digmap::v1::GetServerInfoRequest* /*request*/,
                                              digmap::v1::GetServerInfoResponse* response) {
  if (auto denied = access_->Check(context); !denied.ok()) return denied;
  response->set_version(std::string(kVersion));
  response->set_uptime_seconds(
      std::chrono::duration_cast<std::chrono::seconds>(clock_.SteadyNow() - started_)
          .count());
  response->set_data_dir(data_dir_);
  for (ObjectClass c : kAllObjectClasses)
    response->add_object_classes(std::string(ObjectClassName(c)));
  return grpc::Status::OK;
}

}  // namespace digmap::server
